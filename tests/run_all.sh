#!/usr/bin/env bash
# Runs every test of Vantage on a fresh machine: formatting, lints, the Rust
# unit/integration/doc tests, then the rclpy interop tests (which set up their
# own Python venv with a real ROS 2 Jazzy rclpy on first use).
#
# Usage: tests/run_all.sh            (from anywhere)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"

step() { printf '\n==> %s\n' "$*"; }

step "rustfmt"
cargo fmt --all --check

step "clippy (-D warnings)"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "build release binaries (nodes and CLI, used by the cross-process tests)"
cargo build --workspace --release --locked --bins

step "Rust tests (cargo nextest)"
if ! cargo nextest --version >/dev/null 2>&1; then
    cargo install --locked cargo-nextest
fi
cargo nextest run --workspace --locked --no-fail-fast
step "Rust doc tests"
cargo test --workspace --locked --doc

if [ -x tests/python/run_tests.sh ]; then
    step "rclpy interop tests (real ROS 2 Jazzy peer)"
    bash tests/setup_ros_env.sh
    bash tests/python/run_tests.sh
fi
step "all tests passed"
