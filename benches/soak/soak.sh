#!/usr/bin/env bash
# Soak benchmark (on demand, not in CI): the four nodes with the camera re-publishing
# its 640x480 view at 30 Hz for N minutes; samples every node's resident memory (VmRSS
# from /proc/<pid>/status) every 5 s and checks that none grows by more than the bound
# after a 30 s warm-up, and optionally that none is ever resident beyond a ceiling.
#
# Usage: benches/soak/soak.sh [minutes (default 10)] [bound-MB (default 32)] [ceiling-MB (default none)]
#   env: ROS_DOMAIN_ID (default 90), SOAK_OUT (default out/soak)
# Output: $SOAK_OUT/rss.csv (seconds,node,rss_kB), node logs, and a summary table with
# each node's peak resident memory (VmHWM) at the end;
# exit 1 if a node died, grew beyond the bound or peaked above the ceiling.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
cd "$repo"
minutes=${1:-10}
bound_mb=${2:-32}
ceiling_mb=${3:-0}
out=${SOAK_OUT:-out/soak}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-90}
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
nodes=(camera_sim stitcher grasp_synthesizer viewpoint_policy)

# What tests/run_all.sh builds, minus its tests (-p, or --bins without --examples, resolves
# features differently and rebuilds every crate): nothing to do when it is current.
cargo build --release --locked --workspace --bins --examples
mkdir -p "$out"
declare -A pid
cleanup() {
    for n in "${nodes[@]}"; do
        [ -n "${pid[$n]:-}" ] && kill -TERM "${pid[$n]}" 2>/dev/null || true
    done
    wait 2>/dev/null || true
}
trap cleanup EXIT INT TERM
for n in "${nodes[@]}"; do
    args=()
    [ "$n" = camera_sim ] && args=(-p publish_rate_hz:=30.0)
    "target/release/$n" --ros-args "${args[@]}" 2> "$out/$n.log" &
    pid[$n]=$!
done

rss() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status" 2>/dev/null || echo 0; }
hwm() { awk '/^VmHWM:/ {print $2}' "/proc/$1/status" 2>/dev/null || echo 0; }
echo "seconds,node,rss_kB" > "$out/rss.csv"
start=$(date +%s)
end=$((start + minutes * 60))
while [ "$(date +%s)" -lt "$end" ]; do
    t=$(( $(date +%s) - start ))
    for n in "${nodes[@]}"; do
        if ! kill -0 "${pid[$n]}" 2>/dev/null; then
            echo "FAIL: $n died at ${t}s; its log: $out/$n.log" >&2
            exit 1
        fi
        echo "$t,$n,$(rss "${pid[$n]}")" >> "$out/rss.csv"
    done
    sleep 5
done
echo
ceiling_note=""
[ "$ceiling_mb" -gt 0 ] && ceiling_note=", ceiling ${ceiling_mb} MB"
echo "soak: ${minutes} min, camera at 30 Hz; RSS after the 30 s warm-up -> end (bound +${bound_mb} MB${ceiling_note})"
status=0
for n in "${nodes[@]}"; do
    read -r first last max < <(awk -F, -v n="$n" '$2==n && $1>=30 {if (!f) f=$3; l=$3; if ($3>m) m=$3} END {print f+0, l+0, m+0}' "$out/rss.csv")
    growth=$(( (last - first) / 1024 ))
    peak=$(hwm "${pid[$n]}")
    printf '  %-18s %7d kB -> %7d kB (max %7d kB, peak VmHWM %7d kB): %+d MB\n' "$n" "$first" "$last" "$max" "$peak" "$growth"
    if [ $(( (max - first) / 1024 )) -gt "$bound_mb" ]; then
        echo "  FAIL: $n grew beyond ${bound_mb} MB" >&2
        status=1
    fi
    if [ "$ceiling_mb" -gt 0 ] && [ $(( peak / 1024 )) -gt "$ceiling_mb" ]; then
        echo "  FAIL: $n peaked above ${ceiling_mb} MB" >&2
        status=1
    fi
done
errors=$(grep -c "ERROR" "$out"/*.log | paste -sd' ' || true)
echo "  error lines per log: $errors"
# The stitcher's dropped clouds by reason (StitcherError::QueueFull, ::NoTransform).
full=$(grep -c "for its transform: the queue held" "$out/stitcher.log" || true)
late=$(grep -c "ERROR.*no transform" "$out/stitcher.log" || true)
echo "  stitcher clouds dropped: ${full} from a full queue (max_pending_clouds / max_pending_bytes), ${late} after tf_wait_s"
exit $status
