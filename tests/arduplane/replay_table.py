#!/usr/bin/env python3
"""Replay every recorded ArduPlane flight of the shared data through `mavftc replay` and score it.

    replay_table.py [--airframe F] [--data DIR] [--set k=v ...] [--json]

Inputs: the flights `DIR/*.tlog` with their `*.truth.json` (default `$MAVFTC_SHARED/data/
arduplane` or `<repo>/../shared/data/arduplane`), the companion binary `$MAVFTC_BIN` (default
`target/release/mavftc`), an airframe file (default `airframes/arduplane-plane.identified.toml`)
and `--set` overrides passed to the replay. Output: one row per log — false alarms (declarations
outside every fault's window, boot to end), detection delay (ms after the truth onset, the
PARAM_VALUE echo), blame and whether it names the truth's element, attitude change from onset
to detection (deg, from the log's ATTITUDE) — scored by `score.py` exactly as the live flights.
Deterministic: the replay's clock is the log's.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(HERE))
import score  # noqa: E402


def data_dir(arg: str | None) -> Path:
    if arg:
        return Path(arg)
    shared = os.environ.get("MAVFTC_SHARED")
    return (Path(shared) if shared else REPO.parent / "shared") / "data" / "arduplane"


def replay(binary: str, log: Path, airframe: str, sets: list[str]) -> dict:
    cmd = [binary, "replay", str(log), "--airframe", airframe, "--json"]
    for s in sets:
        cmd += ["--set", s]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--airframe", default=str(REPO / "airframes/arduplane-plane.identified.toml"))
    ap.add_argument("--data")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    binary = os.environ.get("MAVFTC_BIN", str(REPO / "target/release/mavftc"))
    d = data_dir(a.data)
    logs = sorted(d.glob("*.tlog"))
    if not logs:
        print(f"replay_table.py: no tlogs in {d}", file=sys.stderr)
        return 2
    rows, results = [], {}
    for log in logs:
        truth = log.with_suffix(".truth.json")
        rep = replay(binary, log, a.airframe, a.set)
        with tempfile.TemporaryDirectory() as t:
            t = Path(t)
            (t / "truth.json").write_text(truth.read_text())
            (t / "companion.json").write_text(json.dumps(rep))
            (t / "driver.tlog").symlink_to(log)
            s = score.score(t)
        results[log.stem] = s
        rows.append(score.row(log.stem, s))
    if a.json:
        print(json.dumps(results, indent=1))
    else:
        print(score.HEADER)
        print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
