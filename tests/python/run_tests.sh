#!/usr/bin/env bash
# Run the Python interop tests (real ROS 2 Jazzy peer: rclpy + Fast DDS).
#   bash tests/python/run_tests.sh [pytest args...]     e.g. -k selfcheck -x
# Needs `bash tests/setup_ros_env.sh` first (set VANTAGE_ROS_SETUP=1 to run it here).
# Exits with pytest's code; "no tests collected" (5) counts as a failure.
set -uo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
VENV="${VANTAGE_ROS_VENV:-$REPO/.venv-ros}"
TIMEOUT="${VANTAGE_TEST_TIMEOUT:-120}"   # seconds per test (pytest-timeout)

if [ "${VANTAGE_ROS_SETUP:-0}" = 1 ]; then
  bash "$REPO/tests/setup_ros_env.sh" || exit 1
fi
if [ ! -f "$VENV/env.sh" ]; then
  echo "run_tests.sh: $VENV/env.sh missing; run: bash tests/setup_ros_env.sh" >&2
  exit 2
fi
# shellcheck disable=SC1091
. "$VENV/env.sh"

cd "$HERE"
python -m pytest -q -p no:cacheprovider \
  --timeout="$TIMEOUT" --timeout-method=signal \
  --rootdir="$HERE" "$@" "$HERE"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "run_tests.sh: pytest collected no tests: treated as a failure" >&2
  exit 5
fi
exit "$rc"
