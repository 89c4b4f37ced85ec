#!/usr/bin/env python3
"""PointCloud2 delivery to rclpy: a raw subscriber and a numpy publisher (rclpy + Fast DDS).

  python delivery.py sub --seconds 10 --expect-width 640 --expect-height 480 --out r.json
  python delivery.py pub --width 640 --height 480 --rate 30

`sub`: a raw (raw=True) subscriber with sensor-data QoS (best effort, keep last 5,
volatile) on /camera/depth/points. It waits (up to --wait s) for the first sample, then
counts samples for --seconds and measures latency from the header stamp to receipt. The
stamp is read straight from the serialized CDR: a 4-byte encapsulation header, then
int32 sec and uint32 nanosec (little-endian when the encapsulation says CDR_LE). It also
reads width/height/point_step from the CDR to check the size. Writes one JSON object.

`pub`: an rclpy publisher of an organized XYZ float32 cloud of the given size (point_step
16, as camera_sim publishes), built once with numpy, re-stamped and published on a
--rate Hz timer with the same QoS.
"""
import argparse
import array
import json
import struct
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2, PointField

TOPIC = "/camera/depth/points"
QOS = QoSProfile(
    reliability=ReliabilityPolicy.BEST_EFFORT,
    history=HistoryPolicy.KEEP_LAST,
    depth=5,
    durability=DurabilityPolicy.VOLATILE,
)


def parse_header(raw: bytes):
    """(stamp_ns, width, height, point_step, data_len) from a serialized PointCloud2."""
    little = raw[1] & 1  # encapsulation id 0x0000 CDR_BE, 0x0001 CDR_LE
    e = "<" if little else ">"
    sec, nsec = struct.unpack_from(e + "iI", raw, 4)
    # CDR offsets below are relative to byte 4 (after the encapsulation header).
    off = 12  # 4 + 8 (stamp)
    (flen,) = struct.unpack_from(e + "I", raw, off)
    off += 4 + flen  # frame_id incl. NUL
    off = 4 + ((off - 4 + 3) & ~3)
    height, width = struct.unpack_from(e + "II", raw, off)
    off += 8
    (nfields,) = struct.unpack_from(e + "I", raw, off)
    off += 4
    for _ in range(nfields):
        (nlen,) = struct.unpack_from(e + "I", raw, off)
        off += 4 + nlen
        off = 4 + ((off - 4 + 3) & ~3)
        off += 4 + 1 + 3 + 4  # offset u32, datatype u8 (+pad to 4), count u32
    off += 1  # is_bigendian
    off = 4 + ((off - 4 + 3) & ~3)
    point_step, row_step = struct.unpack_from(e + "II", raw, off)
    off += 8
    (dlen,) = struct.unpack_from(e + "I", raw, off)
    return sec * 1_000_000_000 + nsec, width, height, point_step, dlen


def pct(xs, p):
    if not xs:
        return None
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round((len(xs) - 1) * p))]


def run_sub(a):
    rclpy.init()
    node = rclpy.create_node(f"rclpy_delivery_sub_{a.tag or 'x'}".replace("-", "_"))
    st = {"t0": None, "lat": [], "bytes": 0, "bad": 0, "n_before": 0, "recv_ns": []}

    def cb(raw):
        now = time.time_ns()
        stamp, w, h, ps, dlen = parse_header(raw)
        if st["t0"] is None:
            st["t0"] = time.monotonic()
            st["n_before"] += 1
            return
        st["lat"].append((now - stamp) / 1e6)
        st["recv_ns"].append(now)
        st["bytes"] += len(raw)
        if (a.expect_width and w != a.expect_width) or (a.expect_height and h != a.expect_height):
            st["bad"] += 1

    node.create_subscription(PointCloud2, TOPIC, cb, QOS, raw=True)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    print("sub up", flush=True)
    deadline_first = time.monotonic() + a.wait
    while st["t0"] is None and time.monotonic() < deadline_first:
        ex.spin_once(timeout_sec=0.1)
    if st["t0"] is None:
        out = {"error": f"no cloud within {a.wait} s", "received": 0, "hz": 0.0}
    else:
        end = st["t0"] + a.seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=max(0.0, min(0.1, end - time.monotonic())))
        elapsed = time.monotonic() - st["t0"]
        n = len(st["lat"])
        gaps = [(b - c) / 1e6 for c, b in zip(st["recv_ns"], st["recv_ns"][1:])]
        out = {
            "received": n,
            "seconds": round(elapsed, 3),
            "hz": n / elapsed,
            "mb_per_s": st["bytes"] / elapsed / 1e6,
            "sample_bytes": st["bytes"] // n if n else None,
            "lat_p50_ms": pct(st["lat"], 0.5),
            "lat_p99_ms": pct(st["lat"], 0.99),
            "lat_max_ms": max(st["lat"]) if st["lat"] else None,
            "gap_max_ms": max(gaps) if gaps else None,
            "wrong_size": st["bad"],
        }
    out["tag"] = a.tag
    s = json.dumps(out)
    print(s, flush=True)
    if a.out:
        with open(a.out, "w") as f:
            f.write(s + "\n")
    node.destroy_node()
    rclpy.try_shutdown()


def run_pub(a):
    import numpy as np

    rclpy.init()
    node = rclpy.create_node("rclpy_delivery_pub")
    pub = node.create_publisher(PointCloud2, TOPIC, QOS)
    w, h = a.width, a.height
    # An organized cloud like camera_sim's: xyz float32 + 4 bytes padding, some NaN.
    rng = np.random.default_rng(0)
    pts = np.zeros((h, w, 4), dtype=np.float32)
    pts[..., 2] = rng.uniform(0.3, 0.6, size=(h, w)).astype(np.float32)
    pts[..., 0] = (np.arange(w, dtype=np.float32)[None, :] - w / 2) / (0.72 * w) * pts[..., 2]
    pts[..., 1] = (np.arange(h, dtype=np.float32)[:, None] - h / 2) / (0.72 * w) * pts[..., 2]
    pts[: h // 8, :, :3] = np.nan
    msg = PointCloud2()
    msg.header.frame_id = "camera_depth_optical_frame"
    msg.height, msg.width = h, w
    msg.fields = [
        PointField(name=n, offset=o, datatype=PointField.FLOAT32, count=1)
        for n, o in (("x", 0), ("y", 4), ("z", 8))
    ]
    msg.is_bigendian = False
    msg.point_step = 16
    msg.row_step = 16 * w
    msg.data = array.array("B", pts.tobytes())
    msg.is_dense = False
    sent = [0]

    def tick():
        t = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
        pub.publish(msg)
        sent[0] += 1

    node.create_timer(1.0 / a.rate, tick)
    print(f"pub up {w}x{h} at {a.rate} Hz", flush=True)
    t0 = time.monotonic()
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        while a.seconds <= 0 or time.monotonic() - t0 < a.seconds:
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, Exception):  # SIGINT: rclpy shuts the context down
        pass
    el = time.monotonic() - t0
    print(json.dumps({"published": sent[0], "seconds": round(el, 3), "hz": sent[0] / el}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def main():
    p = argparse.ArgumentParser()
    sp = p.add_subparsers(dest="cmd", required=True)
    s = sp.add_parser("sub")
    s.add_argument("--seconds", type=float, default=10.0)
    s.add_argument("--wait", type=float, default=30.0)
    s.add_argument("--expect-width", type=int, default=0)
    s.add_argument("--expect-height", type=int, default=0)
    s.add_argument("--tag", default="")
    s.add_argument("--out", default="")
    q = sp.add_parser("pub")
    q.add_argument("--width", type=int, default=640)
    q.add_argument("--height", type=int, default=480)
    q.add_argument("--rate", type=float, default=30.0)
    q.add_argument("--seconds", type=float, default=0.0, help="0 = until SIGINT")
    a = p.parse_args()
    (run_sub if a.cmd == "sub" else run_pub)(a)


if __name__ == "__main__":
    sys.exit(main())
