#!/usr/bin/env bash
# Peer benchmarks: Vantage vs Open3D (and NumPy), 1 thread each, same inputs.
# Usage: bash benches/peers/run.sh   (not part of the test command; see README.md here)
# Env: PEERS_WORK (scratch dir, default target/peers-work), PEERS_DATE (default today),
#      PEERS_RUNS / PEERS_WARMUP / PEERS_SLOW_RUNS (timed runs, warm-up, slow-op runs).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
VENV="$ROOT/.venv-peers"                  # gitignored by the /.venv* rule
WORK="${PEERS_WORK:-$ROOT/target/peers-work}"
DATE="${PEERS_DATE:-$(date +%F)}"
RUNS="${PEERS_RUNS:-21}"
WARMUP="${PEERS_WARMUP:-3}"
SLOW_RUNS="${PEERS_SLOW_RUNS:-3}"
OPEN3D_VERSION="0.20.0"

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

# Shared libraries Open3D's wheel loads that a slim Debian 12 may lack
# (libusb-1.0-0 for its sensor module; GL/EGL and OpenMP for the rest).
need=()
for pkg in libusb-1.0-0 libgl1 libegl1 libgomp1; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || need+=("$pkg")
done
if [ "${#need[@]}" -gt 0 ]; then
    echo "== apt-get install ${need[*]}"
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}"
fi

# The venv with Open3D and NumPy (reused when already there).
if ! "$VENV/bin/python" -c "import open3d, numpy; assert open3d.__version__ == '$OPEN3D_VERSION'" 2>/dev/null; then
    echo "== venv $VENV: pip install open3d==$OPEN3D_VERSION numpy"
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install -q --upgrade pip
    "$VENV/bin/pip" install -q "open3d==$OPEN3D_VERSION" numpy
fi
# Any other shared library still missing shows here rather than as an import error.
site="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
missing="$(ldd "$site"/open3d/libOpen3D.so.* "$site"/open3d/pybind*.so 2>/dev/null | grep 'not found' | sort -u || true)"
if [ -n "$missing" ]; then
    echo "Open3D needs shared libraries that are not installed:" >&2
    echo "$missing" >&2
    exit 1
fi

echo "== cargo build --release -p vantage-bench"
cargo build --release -q -p vantage-bench

export OMP_NUM_THREADS=1                # Open3D's OpenMP loops: one thread
echo "== ours (vantage-bench, single thread), inputs to $WORK"
"$ROOT/target/release/vantage-bench" --work "$WORK" --runs "$RUNS" --warmup "$WARMUP" --slow-runs "$SLOW_RUNS"
echo "== peer (Open3D / NumPy, OMP_NUM_THREADS=1, nthreads=1)"
"$VENV/bin/python" "$ROOT/benches/peers/peer_open3d.py" --work "$WORK" --out "$ROOT/results/peers" \
    --date "$DATE" --runs "$RUNS" --warmup "$WARMUP" --slow-runs "$SLOW_RUNS"
