#!/usr/bin/env bash
# PointCloud2 delivery to an rclpy (raw=True) subscriber: camera_sim (ros2-client/RustDDS)
# vs an rclpy (Fast DDS) publisher of the same cloud, in one run, 640x480 and 320x240.
#
#   bash benches/rclpy_delivery/run.sh            # ~1.5 min; not part of the test command
#
# Cases per resolution, one after another (never overlapping, 2-core machine):
#   rust->rclpy   target/release/camera_sim -p publish_rate_hz:=30 -> delivery.py sub
#   rclpy->rclpy  delivery.py pub (30 Hz, Fast DDS defaults: SHM + UDPv4) -> delivery.py sub
#   rclpy->rclpy/udp  the same with FASTDDS_BUILTIN_TRANSPORTS=UDPv4 on both ends
#                 (diagnostic: what Fast DDS itself gets without shared memory, i.e. on
#                 the only transport RustDDS has)
#   rust->rclpy/rcvbuf  (a) again with the rclpy subscriber's Fast DDS socket buffers
#                 raised to 4 MB by an XML profile (diagnostic: is the 208 KB default
#                 receive buffer what drops RustDDS's datagrams?)
# Each case also records the host's UDP RcvbufErrors delta (/proc/net/snmp; host-wide).
# Prints one line per case and the ratio rust->rclpy / rclpy->rclpy (PASS >= 0.95).
# Writes results/rclpy_delivery/<date>.json and .md.
# Env: RD_SECONDS (default 10), RD_DOMAIN (default: a free-looking id in 150..229),
#      RD_DATE (default today), RD_UDP_CASE (default 1; 0 skips the UDP-only case),
#      RD_SIZES (default "640x480 320x240"), RD_CAMERA_SIM (default
#      target/release/camera_sim; e.g. one built against a patched RustDDS), RD_DIAG (default 1; 0 skips rust->rclpy/rcvbuf).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
SECS="${RD_SECONDS:-10}"
DATE="${RD_DATE:-$(date +%F)}"
SIZES="${RD_SIZES:-640x480 320x240}"
UDP_CASE="${RD_UDP_CASE:-1}"
DIAG="${RD_DIAG:-1}"
CAMERA_SIM="${RD_CAMERA_SIM:-target/release/camera_sim}"
OUT="$ROOT/results/rclpy_delivery"
WORK="$ROOT/target/rclpy_delivery-work"
mkdir -p "$OUT" "$WORK"

[ -x "$CAMERA_SIM" ] || cargo build --release --bins
bash tests/setup_ros_env.sh >/dev/null
# shellcheck disable=SC1091
. .venv-ros/env.sh
PY="$ROOT/benches/rclpy_delivery/delivery.py"

# A domain id of our own: no other engineer's test uses the same RTPS ports.
if [ -n "${RD_DOMAIN:-}" ]; then
    DOMAIN="$RD_DOMAIN"
else
    DOMAIN=$((150 + $$ % 80))
    # Skip ids whose participant-0 unicast port (7410 + 250*id) is already bound.
    for _ in $(seq 80); do
        port=$((7410 + 250 * DOMAIN))
        ss -lunH "sport = :$port" 2>/dev/null | grep -q . || break
        DOMAIN=$((150 + (DOMAIN - 149) % 80))
    done
fi
export ROS_DOMAIN_ID="$DOMAIN" ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
echo "== domain $DOMAIN, ${SECS} s per case, $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"

PIDS=()
cleanup() { for p in "${PIDS[@]:-}"; do [ -n "$p" ] && kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
stop() { kill -INT "$1" 2>/dev/null || true; for _ in $(seq 50); do kill -0 "$1" 2>/dev/null || return 0; sleep 0.1; done; kill -9 "$1" 2>/dev/null || true; }

# sub <tag> <w> <h> [env...]: runs the subscriber in the foreground, JSON to $WORK/<tag>.json
rcvbuf_errors() { awk '/^Udp:/ {n++; if (n == 1) for (i = 1; i <= NF; i++) if ($i == "RcvbufErrors") c = i; if (n == 2) print $c}' /proc/net/snmp; }
sub() {
    local tag=$1 w=$2 h=$3; shift 3
    local e0; e0=$(rcvbuf_errors)
    env "$@" python "$PY" sub --seconds "$SECS" --wait 30 --expect-width "$w" --expect-height "$h" \
        --tag "$tag" --out "$WORK/$tag.json" >"$WORK/$tag.sub.log" 2>&1 \
        || echo "{\"tag\":\"$tag\",\"error\":\"subscriber failed, see $WORK/$tag.sub.log\",\"hz\":0}" >"$WORK/$tag.json"
    echo $(( $(rcvbuf_errors) - e0 )) >"$WORK/$tag.rcvbuf"
}
# Fast DDS profile for the diagnostic case: UDPv4 with 4 MB socket buffers (the kernel
# caps them at net.core.rmem_max / wmem_max) plus SHM, i.e. the defaults but the buffers.
# (The participant's listenSocketBufferSize is not applied to the builtin transports.)
cat >"$WORK/fastdds_rcvbuf.xml" <<'XML'
<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_big</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="rclpy_delivery_rcvbuf" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>udp_big</transport_id>
        <transport_id>shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
XML

rm -f "$WORK"/*.json
for size in $SIZES; do
    w=${size%x*}; h=${size#*x}
    # camera_sim's intrinsics scaled from the 640x480 defaults of params/vantage.yaml.
    read -r fx fy cx cy < <(python -c "s=$w/640; print(462.0*s, 462.0*s, 319.5*s, 239.5*s)")
    # (a) rust -> rclpy
    "$CAMERA_SIM" --ros-args -p publish_rate_hz:=30.0 \
        -p "camera.intrinsics.width:=$w" -p "camera.intrinsics.height:=$h" \
        -p "camera.intrinsics.fx:=$fx" -p "camera.intrinsics.fy:=$fy" \
        -p "camera.intrinsics.cx:=$cx" -p "camera.intrinsics.cy:=$cy" \
        >/dev/null 2>"$WORK/camera_sim-$size.log" &
    cam=$!; PIDS+=("$cam")
    for _ in $(seq 300); do grep -q " up" "$WORK/camera_sim-$size.log" && break; sleep 0.1; done
    sub "rust-$size" "$w" "$h"
    [ "$DIAG" = 1 ] && sub "rustrcvbuf-$size" "$w" "$h" "FASTRTPS_DEFAULT_PROFILES_FILE=$WORK/fastdds_rcvbuf.xml"
    stop "$cam"
    # (b) rclpy -> rclpy (Fast DDS defaults), then (c) UDPv4 only
    cases=("rclpy-$size:")
    [ "$UDP_CASE" = 1 ] && cases+=("rclpyudp-$size:FASTDDS_BUILTIN_TRANSPORTS=UDPv4")
    for c in "${cases[@]}"; do
        tag=${c%%:*}; e=${c#*:}
        envs=(); [ -n "$e" ] && envs=("$e")
        env "${envs[@]}" python "$PY" pub --width "$w" --height "$h" --rate 30 \
            >"$WORK/$tag.pub.log" 2>&1 &
        pub=$!; PIDS+=("$pub")
        sub "$tag" "$w" "$h" "${envs[@]}"
        stop "$pub"
    done
done

python - "$WORK" "$OUT" "$DATE" "$DOMAIN" "$SECS" "$SIZES" "$CAMERA_SIM" <<'EOF'
import json, os, platform, subprocess, sys
work, out, date, domain, secs, sizes, camera_sim = sys.argv[1:8]
def load(tag):
    try:
        return json.load(open(os.path.join(work, tag + ".json")))
    except Exception as e:
        return {"tag": tag, "error": str(e), "hz": 0.0}
def f(x, d=1):
    return "-" if x is None else f"{x:.{d}f}"
def rcv(tag):
    try:
        return int(open(os.path.join(work, tag + ".rcvbuf")).read())
    except Exception:
        return None
def pub_hz(tag):
    try:
        for line in open(os.path.join(work, tag + ".pub.log")):
            if line.startswith("{"):
                return json.loads(line).get("hz")
    except OSError:
        pass
    return None
rows, lines = [], []
for size in sizes.split():
    rust, py, udp = load(f"rust-{size}"), load(f"rclpy-{size}"), load(f"rclpyudp-{size}")
    rb = load(f"rustrcvbuf-{size}")
    for t, r in ((f"rust-{size}", rust), (f"rclpy-{size}", py), (f"rclpyudp-{size}", udp), (f"rustrcvbuf-{size}", rb)):
        r["udp_rcvbuf_errors"] = rcv(t)
    ratio = rust["hz"] / py["hz"] if py.get("hz") else None
    verdict = "PASS" if ratio is not None and ratio >= 0.95 else "FAIL"
    row = {"size": size, "offered_hz": 30.0, "rust_to_rclpy": rust, "rclpy_to_rclpy": py,
           "rclpy_to_rclpy_pub_hz": pub_hz(f"rclpy-{size}"),
           "ratio": ratio, "verdict": verdict}
    if os.path.exists(os.path.join(work, f"rclpyudp-{size}.json")):
        row["rclpy_to_rclpy_udpv4_only"] = udp
        row["ratio_vs_udpv4_only"] = rust["hz"] / udp["hz"] if udp.get("hz") else None
    if os.path.exists(os.path.join(work, f"rustrcvbuf-{size}.json")):
        row["rust_to_rclpy_sub_rcvbuf_4mb"] = rb
    rows.append(row)
    cases = [("rust->rclpy", rust), ("rclpy->rclpy", py)]
    if "rclpy_to_rclpy_udpv4_only" in row:
        cases.append(("rclpy->rclpy udp", udp))
    if "rust_to_rclpy_sub_rcvbuf_4mb" in row:
        cases.append(("rust->rclpy rcvbuf", rb))
    for name, r in cases:
        if "error" in r:
            lines.append(f"{size} {name:18s} ERROR {r['error']}")
        else:
            lines.append(f"{size} {name:18s} offered 30.0 Hz, received {r['hz']:5.1f} Hz "
                         f"({r['mb_per_s']:5.1f} MB/s), latency p50 {f(r['lat_p50_ms'])} ms, "
                         f"p99 {f(r['lat_p99_ms'])} ms, longest gap {f(r['gap_max_ms'], 0)} ms, "
                         f"UDP rcvbuf drops {r['udp_rcvbuf_errors']}")
    extra = ""
    if row.get("ratio_vs_udpv4_only") is not None:
        extra = f" (vs rclpy->rclpy UDPv4-only: {row['ratio_vs_udpv4_only']:.2f})"
    lines.append(f"{size} ratio rust->rclpy / rclpy->rclpy = {f(ratio, 2)} -> {verdict} (>= 0.95){extra}")
print("\n".join(lines))
try:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
except Exception:
    commit = ""
meta = {"date": date, "commit": commit, "domain": int(domain), "seconds_per_case": float(secs),
        "cores": os.cpu_count(), "loadavg": open("/proc/loadavg").read().split()[:3],
        "kernel": platform.release(),
        "sysctl": {k: open(f"/proc/sys/net/core/{k}").read().strip() for k in ("rmem_default", "rmem_max", "wmem_default", "wmem_max")},
        "qos": "best effort, keep last 5, volatile", "subscriber": "rclpy raw=True, rmw_fastrtps_cpp (Jazzy)",
        "camera_sim": camera_sim, "rd_pace_us": os.environ.get("RD_PACE_US"), "command": "bash benches/rclpy_delivery/run.sh"}
json.dump({"meta": meta, "cases": rows}, open(os.path.join(out, f"{date}.json"), "w"), indent=2)
with open(os.path.join(out, f"{date}.md"), "w") as fh:
    fh.write(f"# rclpy delivery of /camera/depth/points, {date}\n\n")
    fh.write(f"`bash benches/rclpy_delivery/run.sh` (commit {commit}, domain {domain}, {secs} s per case, "
             f"load {' '.join(meta['loadavg'])}, publisher binary `{camera_sim}`). Subscriber: rclpy raw=True, sensor-data QoS.\n\n```\n")
    fh.write("\n".join(lines) + "\n```\n")
print(f"== wrote {out}/{date}.json and .md")
EOF
