#!/usr/bin/env bash
# Runs every cargo-fuzz target of fuzz/ for a bounded time (libFuzzer, nightly).
#
# Usage: benches/fuzz.sh [seconds-per-target (default 60)] [target ...]
# Crashes are written to fuzz/artifacts/<target>/; the script prints them and exits 1
# if any target crashed. Turn each crash into a regression test in the crate it hit
# (reproduce with `cargo +nightly fuzz run <target> <artifact>`).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo/fuzz"
secs=${1:-60}
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(pointcloud2_decode params_loader urdf_loader mesh_loader)
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
    cargo install --locked cargo-fuzz
fi
status=0
for t in "${targets[@]}"; do
    mkdir -p "corpus/$t"
    printf '\n==> %s for %s s\n' "$t" "$secs"
    # -rss_limit_mb: a decode that allocates for a claimed (not real) size shows up as
    # a crash, not as a slow machine.
    if ! cargo +nightly fuzz run -O "$t" "corpus/$t" -- \
        -max_total_time="$secs" -rss_limit_mb=1024 -max_len=65536 -print_final_stats=1 \
        2> "corpus/$t.log"; then
        status=1
    fi
    grep -E '^(stat::number_of_executed_units|stat::peak_rss_mb)|SUMMARY|panicked' "corpus/$t.log" || true
    ls "artifacts/$t" 2>/dev/null | sed "s|^|    crash: fuzz/artifacts/$t/|" || true
done
exit $status
