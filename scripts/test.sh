#!/usr/bin/env bash
# The project's test command (README "Run the tests"; .ci/run calls it).
# 0. Size limits of the product's code (scripts/check-size.py: files ≤ 500, functions ≤ 80 lines).
# 1. Rust: unit, integration and end-to-end tests (release profile: they fly simulations).
# 2. Python interop tests with real pymavlink / MAVProxy / MAVSDK against our binaries, and the
#    live ArduPlane and PX4 SITL flights (skipped where ../shared/tools/{arduplane,px4} is
#    absent).
# Needs: cargo; python3 with the venv made by scripts/setup-python.sh (.venv); socat.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 scripts/check-size.py
cargo test --workspace --release
cargo build --release --bin mavftc
export MAVFTC_BIN="$PWD/target/release/mavftc"
if [ ! -x .venv/bin/python ]; then
  echo "scripts/test.sh: .venv missing; run scripts/setup-python.sh first" >&2
  exit 1
fi
# The ArduPlane and PX4 SITL flights (tests/python/test_arduplane.py, test_px4.py) run here and
# print their figures tables, both autopilots' acceptance criteria (markers arduplane_criteria,
# px4_criteria) included.
.venv/bin/python -m pytest -q tests/python
