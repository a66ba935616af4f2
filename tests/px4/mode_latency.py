#!/usr/bin/env python3
"""How soon PX4 shows a flight-mode change on the onboard link: CURRENT_MODE vs HEARTBEAT.

    unshare --net ../shared/tools/px4/with-px4.sh --speed 1 -- \\
        .venv/bin/python tests/px4/mode_latency.py

Connects like the companion (udpin:127.0.0.1:14540, system 1, component 191), asks for
CURRENT_MODE (id 436) every 4 ms as the companion does (its fast stream interval), counts what
arrives in 4 s, then on the ground (disarmed) switches PX4 with MAV_CMD_DO_SET_MODE through
AUTO.LOITER, POSCTL, AUTO.LOITER, ALTCTL and prints, per switch, the wall time from the command
to the first CURRENT_MODE and to the first HEARTBEAT with the new `custom_mode` (PX4 main mode
in bits 16..23, sub mode in bits 24..31). At --speed 1 wall time is PX4 time. Exit 1 if a
switch was not seen through CURRENT_MODE within 3 s.
"""

from __future__ import annotations

import sys
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav
from score import current_mode_of  # this folder's scorer: one reading of CURRENT_MODE

CURRENT_MODE = 436
SWITCHES = [("AUTO.LOITER", 4, 3), ("POSCTL", 3, 0), ("AUTO.LOITER", 4, 3), ("ALTCTL", 2, 0)]


def main() -> int:
    m = mavutil.mavlink_connection("udpin:127.0.0.1:14540", source_system=1,
                                   source_component=191)
    if m.wait_heartbeat(timeout=30) is None:
        print("no HEARTBEAT from PX4 in 30 s", file=sys.stderr)
        return 1
    m.mav.command_long_send(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, CURRENT_MODE, 4000,
                            0, 0, 0, 0, 0)
    t0, n = time.time(), 0
    while time.time() - t0 < 4:
        x = m.recv_match(blocking=True, timeout=0.2)
        n += x is not None and current_mode_of(x) is not None
    print(f"CURRENT_MODE asked every 4 ms: {n / 4:.1f} Hz received while the mode stays")
    missed = 0
    for name, main_mode, sub in SWITCHES:
        want = (main_mode << 16) | (sub << 24)
        while m.recv_match(blocking=False):
            pass
        t0 = time.time()
        m.mav.command_long_send(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1, main_mode, sub,
                                0, 0, 0, 0)
        t_cm = t_hb = None
        while time.time() - t0 < 3 and (t_cm is None or t_hb is None):
            x = m.recv_match(blocking=True, timeout=0.2)
            if x is None:
                continue
            if t_cm is None and current_mode_of(x) == want:
                t_cm = time.time() - t0
            if (t_hb is None and x.get_type() == "HEARTBEAT" and x.get_srcComponent() == 1
                    and x.custom_mode == want):
                t_hb = time.time() - t0
        missed += t_cm is None
        fmt = lambda t: "not seen" if t is None else f"{t * 1000:.0f} ms"
        print(f"{name:<12} CURRENT_MODE after {fmt(t_cm):>9}, HEARTBEAT after {fmt(t_hb):>9}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
