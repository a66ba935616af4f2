#!/usr/bin/env python3
"""Turn a driver tlog into a shareable recording like `../shared/data/arduplane`'s tlogs.

    record.py IN.tlog OUT.tlog

Input: a tlog written by driver.py (pymavlink `setup_logfile`: 8-byte big-endian UNIX µs of
the *wall* receive time + the raw frame). Output: the same frames, minus what a real vehicle
would not send (SIMSTATE id 164, SIM_STATE id 108, PARAM_VALUE of `SIM_*` parameters,
STATUSTEXT lines starting "SIM "), with every timestamp re-anchored to the vehicle's clock:
`anchor + 1000 × newest autopilot time_boot_ms seen` µs, where anchor = median of
SYSTEM_TIME.time_unix_usec − 1000 × time_boot_ms (so a `--speedup` recording reads as real
time). Contracts: frames keep their order and bytes; frames before the first timestamped
autopilot message get the first such time.
"""

from __future__ import annotations

import os
import statistics
import struct
import sys

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

DROP_IDS = {164, 108}


def frames(path: str):
    """(wall µs, msg) for every decoded message of the tlog."""
    m = mavutil.mavlink_connection(path, dialect="ardupilotmega")
    while True:
        msg = m.recv_match()
        if msg is None:
            return
        if msg.get_type() != "BAD_DATA":
            yield msg


def keep(msg) -> bool:
    if msg.get_msgId() in DROP_IDS:
        return False
    t = msg.get_type()
    if t == "PARAM_VALUE" and str(msg.param_id).startswith("SIM_"):
        return False
    if t == "STATUSTEXT" and str(msg.text).startswith("SIM "):
        return False
    return True


def anchor_us(msgs) -> int:
    offs = [m.time_unix_usec - 1000 * m.time_boot_ms for m in msgs
            if m.get_type() == "SYSTEM_TIME" and m.time_unix_usec > 0]
    if not offs:
        raise SystemExit("record.py: no SYSTEM_TIME with a UTC time in the log")
    return int(statistics.median(offs))


def main(argv) -> int:
    msgs = list(frames(argv[1]))
    anchor = anchor_us(msgs)
    first = next((m.time_boot_ms for m in msgs if m.get_srcComponent() == 1
                  and isinstance(getattr(m, "time_boot_ms", None), int)), 0)
    t_ms, n = first, 0
    with open(argv[2], "wb") as out:
        for m in msgs:
            tb = getattr(m, "time_boot_ms", None) if m.get_srcComponent() == 1 else None
            if isinstance(tb, int) and tb > t_ms:
                t_ms = tb
            if keep(m):
                out.write(struct.pack(">Q", anchor + 1000 * t_ms) + bytes(m.get_msgbuf()))
                n += 1
    print(f"record.py: {n} of {len(msgs)} messages kept, vehicle time {first}..{t_ms} ms",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
