#!/usr/bin/env bash
# Runs every test of Vantage on a fresh machine: formatting, lints, the Rust
# unit/integration/doc tests, the examples, then the rclpy interop tests (which set up
# their own Python venv with a real ROS 2 Jazzy rclpy on first use).
#
# One build profile and one build: the binaries the cross-process and interop tests
# start, the examples and the test executables are all built with `--release` in one
# cargo invocation, so every dependency is compiled once and both cores stay busy
# (clippy's check pass shares the same profile's build scripts and macros). Each crate
# has one integration-test binary. (Setting up the interop tests' venv in the
# background from the start was tried: on 2 cores clippy then took 157-199 s instead
# of 77 s, more than the venv's own 73 s that it hid.)
#
# Usage: tests/run_all.sh            (from anywhere)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"

STEPS=()
step_name=""
step_t0=$SECONDS
t_all=$SECONDS
end_step() {
    if [ -n "$step_name" ]; then
        STEPS+=("$(printf '%5ds  %s' "$((SECONDS - step_t0))" "$step_name")")
    fi
}
step() {
    end_step
    step_name="$*"
    step_t0=$SECONDS
    printf '\n==> %s\n' "$*"
}
summary() {
    local rc=$?
    end_step
    step_name=""
    printf '\n==> step times\n'
    printf '%s\n' "${STEPS[@]}"
    printf '%5ds  total\n' "$((SECONDS - t_all))"
    [ "$rc" -eq 0 ] || printf '\n==> FAILED in step: %s\n' "${STEPS[-1]#*s  }"
}
trap summary EXIT

step "rustfmt"
cargo fmt --all --check

step "clippy (-D warnings)"
cargo clippy --release --workspace --all-targets --locked -- -D warnings

step "build: release binaries, examples and tests (the cross-process tests start the nodes and CLI)"
cargo build --release --workspace --locked --bins --examples --tests

step "Rust tests (cargo nextest, release profile)"
if ! cargo nextest --version >/dev/null 2>&1; then
    cargo install --locked cargo-nextest
fi
cargo nextest run --release --workspace --locked --no-fail-fast

step "Rust doc tests"
cargo test --release --workspace --locked --doc

step "examples (render a view, synthesize a grasp from the PLY it wrote, one episode)"
examples="$repo/target/release/examples"
mkdir -p out/examples
"$examples/render_view" glass 3 out/examples/view.ply
"$examples/grasp_from_ply" out/examples/view.ply
"$examples/one_episode" drill 3

# The batch-engine files' static checks are Rust tests (tests/tests/deploy_files.rs);
# the container image needs a Docker daemon, which the rest of the tests do not.
step "container image (deploy/Dockerfile)"
if ! command -v docker >/dev/null 2>&1; then
    echo "skipped: docker is not installed"
elif ! docker_err=$(docker info 2>&1 >/dev/null); then
    echo "skipped: no Docker daemon reachable ($(printf '%s' "$docker_err" | tail -n 1))"
else
    docker build -f deploy/Dockerfile \
        --build-arg GIT_DESCRIBE="$(git describe --always --dirty 2>/dev/null || true)" -t vantage:test .
    # From the image's own directory, with no repository file: a tiny data generation.
    docker run --rm vantage:test datagen --samples 1 --searches 1 --out /tmp/data
fi

if [ -x tests/python/run_tests.sh ]; then
    step "rclpy interop tests (real ROS 2 Jazzy peer; sets up its venv on first use)"
    bash tests/setup_ros_env.sh
    bash tests/python/run_tests.sh
fi
end_step
step_name=""
printf '\n==> all tests passed\n'
