#!/usr/bin/env python3
"""Fly one ArduPlane SITL flight with the companion beside it, and score it.

    run_flight.py --out DIR [--speedup N] [--loop-rate HZ] [--airframe F] [--mode monitor]
                  [--set KEY=VALUE]... -- DRIVER_ARGS...      (see driver.py --help)

Outside the SITL's namespace it re-runs itself under
`unshare --net $MAVFTC_SHARED/tools/arduplane/with-arduplane.sh --speedup N [--param F]`
(shared = `$MAVFTC_SHARED`, else `<repo>/../shared`; needs root). Inside it starts
`mavftc run --connect tcpout:127.0.0.1:5762 --mode M --summary-json DIR/companion.json`
(binary: `$MAVFTC_BIN`, else `<repo>/target/release/mavftc`), then the driver on 5760, stops
the companion with SIGINT when the driver is done, and scores (score.py).
Outputs in DIR: truth.json, driver.tlog, driver.log, companion.json / .out / .err / .tlog, sitl/
(the SITL's files), score.json. Prints the score row; exit 0 when the flight was flown and
scored (the criteria are judged by the caller: tests/python/test_arduplane.py).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(HERE.parent))
import flight_common  # noqa: E402  (tests/flight_common.py)
from flight_common import mavftc_bin, shared_dir, stop  # noqa: E402,F401



def with_arduplane() -> Path:
    return shared_dir() / "tools" / "arduplane" / "with-arduplane.sh"



def parse(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--speedup", type=float, default=4.0)
    p.add_argument("--loop-rate", type=int, help="SCHED_LOOP_RATE (Hz) via a --param file")
    p.add_argument("--link-hz", type=int,
                   help="debug aid: SERIAL1 (port 5762, second MAVLink instance)'s own stream rates (MAV2_*) from boot, for a companion "
                        "that cannot yet negotiate its streams; not for the criteria")
    p.add_argument("--airframe")
    p.add_argument("--mode", default="monitor")
    p.add_argument("--set", action="append", default=[], dest="sets")
    p.add_argument("--no-companion", action="store_true", help="fly the driver alone")
    p.add_argument("--inside", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("driver_args", nargs=argparse.REMAINDER)
    a = p.parse_args(argv)
    if a.driver_args[:1] == ["--"]:
        a.driver_args = a.driver_args[1:]
    return a


def outside(a, argv) -> int:
    a.out.mkdir(parents=True, exist_ok=True)
    cmd = ["unshare", "--net", str(with_arduplane()), "--speedup", f"{a.speedup:g}"]
    lines = [f"SCHED_LOOP_RATE {a.loop_rate}"] if a.loop_rate else []
    if a.link_hz:
        lines += [f"MAV2_{g} {a.link_hz}" for g in ("EXTRA1", "EXTRA2", "RAW_SENS", "RC_CHAN")]
    if lines:
        pf = a.out / "extra.parm"
        pf.write_text("\n".join(lines) + "\n")
        cmd += ["--param", str(pf)]
    cmd += ["--", sys.executable, str(Path(__file__).resolve()), "--inside", *argv]
    sitl = a.out / "sitl"
    shutil.rmtree(sitl, ignore_errors=True)
    env = dict(os.environ, ARDUPLANE_RUN_DIR=str(sitl), MAVLINK20="1")
    r = subprocess.run(cmd, env=env)
    if r.returncode != 0:
        return r.returncode
    sys.path.insert(0, str(HERE))
    import score

    return score.main(["score.py", str(a.out)])


def start_companion(a) -> subprocess.Popen:
    return flight_common.start_companion("tcpout:127.0.0.1:5762", a.out, a.mode, a.airframe, a.sets,
                                         ["--tlog", str(a.out / "companion.tlog")])


def wait_listening(port: int, wall_s: float = 30.0) -> bool:
    """True once something listens on 127.0.0.1:port (the SITL opens SERIAL1 only after its
    SERIAL0 client arrived, and `mavftc run` refuses an address that is not open yet)."""
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        r = subprocess.run(["ss", "-ltnH"], capture_output=True, text=True)
        if f":{port} " in r.stdout:
            return True
        time.sleep(0.05)
    return False


def inside(a) -> int:
    args = [*a.driver_args, "--truth", str(a.out / "truth.json"),
            "--tlog", str(a.out / "driver.tlog")]
    t0 = time.monotonic()
    log = open(a.out / "driver.log", "wb")
    drv = subprocess.Popen([sys.executable, str(HERE / "driver.py"), *args], stderr=log,
                           env=dict(os.environ, MAVLINK20="1"))
    comp = None
    if not a.no_companion:
        if wait_listening(5762):
            comp = start_companion(a)
        else:
            print("run_flight: SERIAL1 (5762) never listened", file=sys.stderr)
    drc = drv.wait()
    wall = time.monotonic() - t0
    rc = stop(comp) if comp else 0
    (a.out / "wall_s.txt").write_text(f"{wall:.1f}\n")
    print(f"run_flight: driver exit {drc}, companion exit {rc}, {wall:.1f} s wall",
          file=sys.stderr)
    if not a.no_companion and not (a.out / "companion.json").exists():
        print("run_flight: the companion wrote no summary", file=sys.stderr)
        return 3
    return 0 if drc == 0 else 4


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    a = parse(argv)
    return inside(a) if a.inside else outside(a, argv)


if __name__ == "__main__":
    sys.exit(main())
