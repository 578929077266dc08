#!/usr/bin/env bash
# The whole test suite: what CI runs (.ci/run calls this) and what the README's test command runs.
# Builds with the test profile (optimised, debug assertions on) so property tests run fast.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== cargo test (all targets, doc tests included) =="
cargo test --all-targets
cargo test --doc
