#!/usr/bin/env bash
# The whole test suite: what CI runs (.ci/run calls this) and what the README's test command runs.
# Builds with the test profile (optimised, debug assertions on) so property tests run fast.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== Python peers (Pinocchio, example-robot-data, Coal) in .venv =="
bash scripts/setup-python.sh
echo "== cargo test (all targets) =="
cargo test --all-targets
echo "== doc tests (README examples included) =="
cargo test --doc
echo "== benchmark harness, quick mode (checks it runs; no timing is asserted) =="
cargo run --profile test --example bench_report -- --quick
