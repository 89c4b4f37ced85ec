#!/usr/bin/env bash
# Runs one episode over ROS 2 while recording it into a rosbag2 (MCAP) bag, then prints
# the analyser's summary of the bag.
#
#   launch_scripts/record_episode.sh [object=drill] [seed=3] [policy=heuristic] [bag=out/bags/<object>_<seed>_<time>]
#   launch_scripts/record_episode.sh drill 3 heuristic out/bags/drill3 && \
#     target/release/vantage_bag analyze out/bags/drill3 --plots out/bags/drill3/plots
#
# Env: ROS_DOMAIN_ID, RECORD_ARGS (extra bag_recorder options, e.g. "--rosout").
# The recorder starts before the nodes, so it sees every message; it is stopped with
# SIGINT after the episode, which finalizes the bag (MCAP summary, metadata.yaml).
# Exit status: vantage_ctl's (0 = grasp found).
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
OBJECT="${1:-drill}"
SEED="${2:-3}"
POLICY="${3:-heuristic}"
BAG="${4:-$REPO/out/bags/${OBJECT}_${SEED}_$(date +%Y%m%d-%H%M%S)}"

build_if_stale
for b in bag_recorder vantage_bag; do
  [ -x "$BIN/$b" ] || (cd "$REPO" && cargo build --release -q -p bag_recorder -p vantage-bag --bins)
done
mkdir -p "$LOGS" "$(dirname "$BAG")"
REC_PID=""
stop_recorder() {
  [ -n "$REC_PID" ] || return 0
  kill -INT "$REC_PID" 2>/dev/null || true
  for _ in $(seq 100); do kill -0 "$REC_PID" 2>/dev/null || break; sleep 0.1; done
  kill -KILL "$REC_PID" 2>/dev/null || true
  wait "$REC_PID" 2>/dev/null || true
  REC_PID=""
}
trap 'stop_recorder; stop_nodes' EXIT
trap 'echo "interrupted" >&2; exit 130' INT TERM
# shellcheck disable=SC2086
"$BIN/bag_recorder" -o "$BAG" ${RECORD_ARGS:-} >"$LOGS/bag_recorder.log" 2>&1 &
REC_PID=$!
start_nodes
wait_nodes_up 30
echo "nodes up (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, logs in $LOGS); recording into $BAG" >&2
set +e
"$BIN/vantage_ctl" start-episode --object "$OBJECT" --seed "$SEED" --policy "$POLICY" --timeout 120
rc=$?
set -e
sleep 0.5   # let the last messages (result, markers) reach the recorder
stop_recorder
echo "bag: $BAG" >&2
"$BIN/vantage_bag" analyze "$BAG" || true
exit "$rc"
