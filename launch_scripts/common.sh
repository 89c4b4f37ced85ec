# Shared by run_episode.sh and start_nodes.sh (sourced, not run).
# Builds the release binaries when missing or older than the sources, and starts the
# four nodes in their own process group with logs in out/logs/<node>.log.
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BIN="$REPO/target/release"
LOGS="$REPO/out/logs"
NODES=(camera_sim stitcher grasp_synthesizer viewpoint_policy)
PARAMS="$REPO/params/vantage.yaml"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-0}"

build_if_stale() {
  local stale=0 b newest
  for b in "${NODES[@]}" vantage_ctl; do [ -x "$BIN/$b" ] || stale=1; done
  if [ "$stale" = 0 ]; then
    newest="$(find "$REPO/crates" "$REPO/nodes" "$REPO/urdf" "$REPO/Cargo.toml" "$REPO/Cargo.lock" \
      -type f -newer "$BIN/vantage_ctl" -print -quit 2>/dev/null)"
    [ -n "$newest" ] && stale=1
  fi
  if [ "$stale" = 1 ]; then
    echo "building release binaries (cargo build --release --bins) ..." >&2
    (cd "$REPO" && cargo build --release --bins -q)
  fi
}

PIDS=()
start_nodes() {
  mkdir -p "$LOGS"
  local n
  for n in "${NODES[@]}"; do
    "$BIN/$n" --ros-args --params-file "$PARAMS" >"$LOGS/$n.log" 2>&1 &
    PIDS+=("$!")
    # Staggered: RustDDS participants that start in the same instant are sometimes
    # not discovered by an already-running Fast DDS peer (a ros2 daemon, RViz) in
    # LOCALHOST mode; 0.3 s apart they always were in our tests.
    sleep 0.3
  done
}

wait_nodes_up() { # wait_nodes_up TIMEOUT_S
  local deadline=$((SECONDS + $1)) n ok
  while :; do
    ok=1
    for n in "${NODES[@]}"; do grep -q "$n up" "$LOGS/$n.log" 2>/dev/null || ok=0; done
    [ "$ok" = 1 ] && return 0
    for p in "${PIDS[@]}"; do
      if ! kill -0 "$p" 2>/dev/null; then echo "a node exited during start-up; see $LOGS/" >&2; return 1; fi
    done
    [ "$SECONDS" -ge "$deadline" ] && { echo "nodes not up after $1 s; see $LOGS/" >&2; return 1; }
    sleep 0.2
  done
}

stop_nodes() {
  local p
  [ "${#PIDS[@]}" -gt 0 ] || return 0
  kill -TERM "${PIDS[@]}" 2>/dev/null || true
  for _ in $(seq 50); do
    local alive=0
    for p in "${PIDS[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
  kill -KILL "${PIDS[@]}" 2>/dev/null || true
  wait "${PIDS[@]}" 2>/dev/null || true
  PIDS=()
}
