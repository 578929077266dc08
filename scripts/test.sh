#!/usr/bin/env bash
# The whole test suite: what CI runs (.ci/run calls this) and what the README's test command runs.
# Builds with the test profile (optimised, debug assertions on) so property tests run fast.
set -euo pipefail
cd "$(dirname "$0")/.."
# A clean build gains nothing from incremental caches; they would cost several GB of disk.
export CARGO_INCREMENTAL="${CARGO_INCREMENTAL:-0}"
export DEBIAN_FRONTEND=noninteractive   # the apt-get installs below never prompt
echo "== disk: $(df -h . | awk 'NR==2 {print $4 " free of " $2}') (a clean build and test run needs about 2 GB) =="
echo "== system tools of the DDS tests (unshare, ip: each DDS test runs in a private network namespace) =="
if ! command -v unshare >/dev/null || ! { command -v ip >/dev/null || [ -x /usr/sbin/ip ] || [ -x /sbin/ip ]; }; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        apt-get update -qq && apt-get install -y -qq util-linux iproute2
    else
        echo "missing unshare (util-linux) or ip (iproute2): install them; DDS tests never run un-isolated" >&2
    fi
fi
if [ ! -e /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq && apt-get install -y -qq fonts-dejavu-core   # text of the plots
fi
# tests/ros_package.rs configures, builds and installs CMakeLists.txt: cmake, make and the C and
# C++ compilers CMake's project() checks for.
if ! command -v cmake >/dev/null || ! command -v make >/dev/null || ! command -v c++ >/dev/null || ! command -v cc >/dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        apt-get update -qq && apt-get install -y -qq cmake make g++ gcc
    else
        echo "missing cmake, make or a C/C++ compiler: install them (tests/ros_package.rs builds CMakeLists.txt)" >&2
    fi
fi
echo "== Python peers (Pinocchio, example-robot-data, Coal, rosbags, cyclonedds, catkin_pkg) in .venv =="
bash scripts/setup-python.sh
echo "== format and lints: cargo fmt --check (rustfmt.toml), cargo clippy with warnings as errors =="
if ! cargo fmt --version >/dev/null 2>&1; then rustup component add rustfmt; fi
if ! cargo clippy --version >/dev/null 2>&1; then rustup component add clippy; fi
cargo fmt --check || { echo "the tree is not formatted: run cargo fmt" >&2; exit 1; }
cargo clippy --all-targets --profile test -- -D warnings
echo "== cargo test (all targets) =="
cargo test --all-targets
echo "== doc tests (README examples included) =="
cargo test --doc
echo "== benchmark harness, quick mode (checks it runs; no timing is asserted) =="
cargo run --profile test --example bench_report -- --quick
echo "== done; build output: $(du -sh target 2>/dev/null | cut -f1) in target/ =="
