"""The peer side of the Vantage peer benchmarks: Open3D and NumPy on the inputs that
`vantage-bench` exported, compared with the timings it measured.

Run through `bash benches/peers/run.sh` (which sets OMP_NUM_THREADS=1 before Python
starts). Usage: peer_open3d.py --work DIR --out results/peers [--date YYYY-MM-DD]
"""

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import open3d as o3d

# Targets of issue 8, as ratios peer time / our time (higher is better for us).
TARGETS = {
    "render_640x480": 3.0,
    "voxel_7.5mm": 2.0,
    "normals_k30_r15mm": 3.0,
    "ransac_1000": 3.0,
    "ransac_1000_same_work": 3.0,
    "grasp_synthesize_vs_numpy": 10.0,
}
SYNTHESIS_BUDGET_MS = 20.0
VOXEL = 0.0075
NORMAL_RADIUS, NORMAL_NN = 0.015, 30
RANSAC = dict(distance_threshold=0.005, ransac_n=3, num_iterations=1000)


def timeit(fn, warmup, runs, setup=None):
    """Median and min wall time (ms) of fn(setup()) after warm-up; setup is untimed."""
    arg = None
    for _ in range(warmup):
        if setup:
            arg = setup()
        fn(arg)
    samples = []
    for _ in range(max(runs, 1)):
        if setup:
            arg = setup()
        t0 = time.perf_counter()
        fn(arg)
        samples.append((time.perf_counter() - t0) * 1e3)
    return {"median_ms": statistics.median(samples), "min_ms": min(samples), "runs": len(samples)}


def pixel_rays(k, world_from_camera):
    """Rays through our pixel centres: pixel (u, v) at integer coordinates, direction
    ((u - cx) / fx, (v - cy) / fy, 1) in the optical frame (z forward, y down), in the
    world frame, unnormalised (z component 1 in the camera frame)."""
    u, v = np.meshgrid(np.arange(k["width"]), np.arange(k["height"]))
    d_cam = np.stack([(u - k["cx"]) / k["fx"], (v - k["cy"]) / k["fy"], np.ones_like(u, float)], -1)
    r, t = world_from_camera[:3, :3], world_from_camera[:3, 3]
    d = d_cam @ r.T
    o = np.broadcast_to(t, d.shape)
    return np.concatenate([o, d], -1).astype(np.float32)


def open3d_pinhole_rays(k, world_from_camera):
    """Open3D's own pinhole rays. Open3D shoots through (u + 0.5, v + 0.5) with pixel
    u spanning [u, u + 1), so our principal point cx (pixel centres at integers) is
    cx + 0.5 in its convention."""
    kmat = np.array([[k["fx"], 0, k["cx"] + 0.5], [0, k["fy"], k["cy"] + 0.5], [0, 0, 1]])
    ext = np.linalg.inv(world_from_camera)
    return o3d.t.geometry.RaycastingScene.create_rays_pinhole(
        o3d.core.Tensor(kmat), o3d.core.Tensor(ext), k["width"], k["height"]
    ).numpy()


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def numpy_all_pairs(points, normals, min_w, max_w, threshold, block=256):
    """Brute-force antipodal scoring of every pair (i < j), vectorised in row blocks:
    quality 180 - (A + B) degrees with A, B the angles between the contact line and
    each normal (either sign), for pairs min_w <= |pb - pa| <= max_w."""
    n = len(points)
    nrm = unit(normals)
    best, scored, above = -1.0, 0, 0
    min2, max2 = min_w * min_w, max_w * max_w
    for i0 in range(0, n, block):
        i1 = min(i0 + block, n)
        pa, na = points[i0:i1, None, :], nrm[i0:i1, None, :]
        pb, nb = points[None, i0 + 1:, :], nrm[None, i0 + 1:, :]
        line = pb - pa
        d2 = np.einsum("ijk,ijk->ij", line, line)
        # Column j of this block is point i0 + 1 + j; keep j + i0 + 1 > row index.
        upper = np.arange(i0 + 1, n)[None, :] > np.arange(i0, i1)[:, None]
        mask = upper & (d2 >= min2) & (d2 <= max2)
        d = np.sqrt(d2)
        with np.errstate(invalid="ignore", divide="ignore"):
            ca = np.abs(np.einsum("ijk,ijk->ij", line, np.broadcast_to(na, line.shape))) / d
            cb = np.abs(np.einsum("ijk,ijk->ij", line, np.broadcast_to(nb, line.shape))) / d
        q = 180.0 - np.degrees(np.arccos(np.clip(ca, 0, 1)) + np.arccos(np.clip(cb, 0, 1)))
        q = np.clip(q, 0, 180)
        qm = q[mask]
        scored += qm.size
        above += int((qm >= threshold).sum())
        if qm.size:
            best = max(best, float(qm.max()))
    return {"pairs_scored": scored, "above_threshold": above, "best_quality": best}


def cpu_model():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--date", default=datetime.date.today().isoformat())
    ap.add_argument("--runs", type=int, default=21)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--slow-runs", type=int, default=3)
    args = ap.parse_args()
    if os.environ.get("OMP_NUM_THREADS") != "1":
        sys.exit("set OMP_NUM_THREADS=1 before starting Python (run.sh does)")
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    o3d.utility.random.seed(0)
    w = args.work
    ours = json.loads((w / "ours.json").read_text())
    cam = json.loads((w / "camera.json").read_text())
    world_from_camera = np.array(cam["world_from_camera"], float)
    peer, checks = {}, {}

    # Depth render: Open3D ray casting of the same OBJ, same pose and intrinsics.
    legacy = o3d.io.read_triangle_mesh(str(w / "scene.obj"))
    tmesh = o3d.t.geometry.TriangleMesh.from_legacy(legacy)
    scene = o3d.t.geometry.RaycastingScene(nthreads=1)
    scene.add_triangles(tmesh)
    scene.cast_rays(o3d.core.Tensor(np.zeros((1, 6), np.float32)), nthreads=1)  # builds the BVH
    cam_z = world_from_camera[:3, 2]
    for k in cam["intrinsics"]:
        name = f"render_{k['name']}"
        rays_np = pixel_rays(k, world_from_camera)
        o3d_rays = open3d_pinhole_rays(k, world_from_camera)
        dir_err = float(np.abs(unit(o3d_rays[..., 3:]) - unit(rays_np[..., 3:].astype(float))).max())
        rays = o3d.core.Tensor(rays_np)
        t = timeit(lambda _: scene.cast_rays(rays, nthreads=1), args.warmup, args.runs)
        t_hit = scene.cast_rays(rays, nthreads=1)["t_hit"].numpy()
        # t_hit is in units of the direction's length; our directions have camera-frame
        # z = 1, so t_hit is z depth already. Convert generally: z = t * (d . camera z).
        z = t_hit * (rays_np[..., 3:].astype(float) @ cam_z)
        z[~np.isfinite(t_hit)] = np.nan
        z[(z < cam["min_range"]) | (z > cam["max_range"])] = np.nan
        ours_depth = np.load(w / f"depth_{k['name']}.npy")
        both = np.isfinite(z) & np.isfinite(ours_depth)
        diff = np.abs(z[both] - ours_depth[both])
        pixels = k["width"] * k["height"]
        t["rays_per_s"] = pixels / (t["median_ms"] * 1e-3)
        peer[name] = t
        checks[name] = {
            "open3d_pinhole_vs_our_rays_max_direction_error": dir_err,
            "hit_mask_agreement": float((np.isfinite(z) == np.isfinite(ours_depth)).mean()),
            "both_hit": int(both.sum()),
            "max_diff_mm": float(diff.max() * 1e3),
            "p99_diff_mm": float(np.percentile(diff, 99) * 1e3),
            "within_1mm_fraction": float((diff <= 1e-3).mean()),
        }

    # Voxel downsampling of the ~300k world cloud.
    cloud = np.load(w / "cloud_300k.npy").astype(np.float64)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud))
    t = timeit(lambda _: pcd.voxel_down_sample(VOXEL), args.warmup, args.runs)
    t["output"] = len(pcd.voxel_down_sample(VOXEL).points)
    peer["voxel_7.5mm"] = t
    checks["voxel_7.5mm"] = {"ours_output": ours["ops"]["voxel_7.5mm"]["output"], "open3d_output": t["output"]}

    # Normals of our downsampled cloud (a fresh cloud each run: no prior normals).
    down = np.load(w / "cloud_down.npy").astype(np.float64)
    param = o3d.geometry.KDTreeSearchParamHybrid(radius=NORMAL_RADIUS, max_nn=NORMAL_NN)
    fresh = lambda: o3d.geometry.PointCloud(o3d.utility.Vector3dVector(down))  # noqa: E731
    peer["normals_k30_r15mm"] = timeit(lambda p: p.estimate_normals(param), args.warmup, args.runs, fresh)
    p = fresh()
    p.estimate_normals(param)
    dots = np.abs(np.einsum("ij,ij->i", np.asarray(p.normals), np.load(w / "normals_down.npy")))
    checks["normals_k30_r15mm"] = {
        "points": len(down),
        "within_1deg_fraction": float((dots >= np.cos(np.radians(1))).mean()),
        "median_angle_deg": float(np.degrees(np.arccos(np.clip(np.median(dots), 0, 1)))),
    }

    # RANSAC plane: a fixed 1000 iterations (probability 1.0 never stops early) and the default.
    for name, prob in [("ransac_1000", 1.0), ("ransac_default", None)]:
        kw = dict(RANSAC, **({"probability": prob} if prob is not None else {}))
        peer[name] = timeit(lambda _: pcd.segment_plane(**kw), 1, args.slow_runs)
        model, inliers = pcd.segment_plane(**kw)
        nrm = np.array(model[:3]) * np.sign(model[2])
        peer[name]["plane"] = {"normal": nrm.tolist(), "d": float(model[3] * np.sign(model[2])), "inliers": len(inliers)}

    # Brute-force all-pairs scoring in NumPy of our contacts.
    gp = ours["grasp_params"]
    contacts = np.load(w / "contacts.npy")
    cnormals = np.load(w / "contact_normals.npy")
    score = lambda _: numpy_all_pairs(contacts, cnormals, gp["min_width"], gp["max_width"], gp["quality_threshold"])  # noqa: E731
    peer["numpy_all_pairs"] = timeit(score, 1, max(args.runs // 2, 3))
    res = score(None)
    peer["numpy_all_pairs"].update(res, contacts=len(contacts))
    sp = ours["ops"]["grasp_score_pairs"]
    checks["grasp_pairs"] = {
        "ours_pairs_scored": sp["pairs_scored"], "numpy_pairs_scored": res["pairs_scored"],
        "ours_best_quality": sp["best_quality"], "numpy_best_quality": res["best_quality"],
    }

    o = ours["ops"]
    rows = [
        ("render_640x480", o["render_640x480"], peer["render_640x480"], "Open3D cast_rays"),
        ("render_320x240", o["render_320x240"], peer["render_320x240"], "Open3D cast_rays"),
        ("voxel_7.5mm", o["voxel_7.5mm"], peer["voxel_7.5mm"], "voxel_down_sample"),
        ("normals_k30_r15mm", o["normals_k30_r15mm"], peer["normals_k30_r15mm"], "estimate_normals"),
        ("ransac_1000", o["ransac_1000_subsampled"], peer["ransac_1000"], "segment_plane p=1.0 (ours: 20k-point scoring)"),
        ("ransac_1000_same_work", o["ransac_1000_full"], peer["ransac_1000"], "segment_plane p=1.0 (ours: every point scored)"),
        ("ransac_default", o["ransac_early_subsampled"], peer["ransac_default"], "segment_plane default p (ours: same early stop)"),
        ("grasp_synthesize_vs_numpy", o["grasp_synthesize_3view"], peer["numpy_all_pairs"], "numpy all-pairs scoring"),
        ("grasp_score_pairs_vs_numpy", o["grasp_score_pairs"], peer["numpy_all_pairs"], "numpy all-pairs scoring"),
    ]
    table = []
    print(f"{'operation':28} {'ours ms':>9} {'peer ms':>10} {'ratio':>8}  target  verdict  peer call")
    for name, ou, pe, call in rows:
        ratio = pe["median_ms"] / ou["median_ms"]
        target = TARGETS.get(name)
        ok = None if target is None else ratio >= target
        note = ""
        if name == "grasp_synthesize_vs_numpy":
            under = ou["median_ms"] < SYNTHESIS_BUDGET_MS
            ok = ok and under
            note = f"median {ou['median_ms']:.2f} ms {'<' if under else '>='} {SYNTHESIS_BUDGET_MS:.0f} ms"
        verdict = "-" if ok is None else ("PASS" if ok else "FAIL")
        tgt = "-" if target is None else f">={target:g}x"
        print(f"{name:28} {ou['median_ms']:9.3f} {pe['median_ms']:10.3f} {ratio:7.1f}x  {tgt:>6}  {verdict:7}  {call} {note}")
        table.append({"operation": name, "ours_ms": ou["median_ms"], "peer_ms": pe["median_ms"], "ratio": ratio,
                      "target": target, "verdict": verdict, "peer_call": call, "note": note})
    for name, c in checks.items():
        print(f"check {name}: {json.dumps(c)}")

    env = {
        "date": args.date, "open3d": o3d.__version__, "numpy": np.__version__,
        "python": platform.python_version(), "cpu": cpu_model(), "nproc": os.cpu_count(),
        "threads": 1, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
        "rustc": subprocess.run(["rustc", "--version"], capture_output=True, text=True).stdout.strip(),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"environment": env, "table": table, "checks": checks, "ours": ours, "peer": peer}
    (args.out / f"{args.date}.json").write_text(json.dumps(result, indent=2) + "\n")
    md = [f"# Peer benchmarks {args.date}", "",
          f"Open3D {env['open3d']}, NumPy {env['numpy']}, Python {env['python']}, {env['rustc']}; "
          f"{env['cpu']} ({env['nproc']} cores), 1 thread each side, median of timed runs after warm-up.",
          "Rerun: `bash benches/peers/run.sh`.", "",
          "| operation | ours (ms) | peer (ms) | ratio | target | verdict | peer call |",
          "| --- | ---: | ---: | ---: | ---: | --- | --- |"]
    for r in table:
        tgt = "-" if r["target"] is None else f">= {r['target']:g}x"
        md.append(f"| {r['operation']} | {r['ours_ms']:.3f} | {r['peer_ms']:.3f} | {r['ratio']:.1f}x | {tgt} | "
                  f"{r['verdict']} | {r['peer_call']} {r['note']} |")
    md += ["", "Checks (same inputs, same answers):", ""]
    md += [f"- {name}: `{json.dumps(c)}`" for name, c in checks.items()]
    (args.out / f"{args.date}.md").write_text("\n".join(md) + "\n")
    print(f"wrote {args.out / (args.date + '.json')} and {args.out / (args.date + '.md')}")


if __name__ == "__main__":
    main()
