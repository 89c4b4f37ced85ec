#!/usr/bin/env bash
# Runs one episode over ROS 2: starts the four nodes, calls
# /viewpoint_policy/start_episode through vantage_ctl, prints the /grasp_result and
# stops the nodes (also on Ctrl-C). Exit status: vantage_ctl's (0 = grasp found).
#
#   launch_scripts/run_episode.sh [object=drill] [seed=3] [policy=heuristic]
#   ROS_DOMAIN_ID=7 launch_scripts/run_episode.sh bowl 5 random
set -euo pipefail
. "$(dirname "${BASH_SOURCE[0]}")/common.sh"
OBJECT="${1:-drill}"
SEED="${2:-3}"
POLICY="${3:-heuristic}"

build_if_stale
trap 'stop_nodes' EXIT
trap 'echo "interrupted" >&2; exit 130' INT TERM
start_nodes
wait_nodes_up 30
echo "nodes up (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, logs in $LOGS); episode $OBJECT seed $SEED policy $POLICY" >&2
set +e
"$BIN/vantage_ctl" start-episode --object "$OBJECT" --seed "$SEED" --policy "$POLICY" --timeout 120
rc=$?
set -e
exit "$rc"
