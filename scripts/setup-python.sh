#!/usr/bin/env bash
# Create the venv (default .venv; override with VENV=path) with the pinned Python peers
# used by tests/python: pymavlink, MAVProxy headless without its GUI dependencies,
# MAVSDK (native 4.x wheel), pytest. Only PyPI is needed. Safe to re-run.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${VENV:-.venv}"
python3 -m venv "$VENV"
"$VENV/bin/pip" install -q --disable-pip-version-check -r tests/python/requirements.txt
# MAVProxy's own requirements pull ~1.3 GB of GUI libraries; headless needs none of them
# (what it imports headless is pinned in requirements.txt).
"$VENV/bin/pip" install -q --disable-pip-version-check --no-deps -r tests/python/requirements-nodeps.txt
# Smoke check: every peer imports, and MAVProxy's entry script is there.
"$VENV/bin/python" -c "import pymavlink, serial, numpy, PIL, pytest, MAVProxy; from mavsdk.asyncio import Mavsdk"
test -f "$VENV/bin/mavproxy.py" && test -f "$VENV/bin/mavgen.py" && test -f "$VENV/bin/mavlogdump.py"
echo "setup-python.sh: $VENV ready ($("$VENV/bin/python" --version))"
