#!/usr/bin/env python3
"""Does ATTITUDE's body rate lag the IMU's gyro? Per axis, the delay of HIGHRES_IMU's gyro that
best matches ATTITUDE's rollspeed / pitchspeed / yawspeed, and the RMS difference there and at 0.

Usage: MAVLINK20=1 attitude_rate_lag.py LOG.tlog [LOG.tlog ...]

Both series on the autopilot clock (ATTITUDE `time_boot_ms`, HIGHRES_IMU `time_usec`),
interpolated to a 2 ms grid; delays from −60 to +60 ms in 2 ms steps (positive: ATTITUDE later).
Needs numpy and pymavlink (the project's .venv has both).
"""
import os
import sys

import numpy as np
from pymavlink import mavutil


def main() -> None:
    for path in sys.argv[1:]:
        m = mavutil.mavlink_connection(path)
        att, imu = [], []
        while (x := m.recv_match(type=["ATTITUDE", "HIGHRES_IMU"])) is not None:
            if x.get_type() == "ATTITUDE":
                att.append((x.time_boot_ms / 1e3, x.rollspeed, x.pitchspeed, x.yawspeed))
            else:
                imu.append((x.time_usec / 1e6, x.xgyro, x.ygyro, x.zgyro))
        att, imu = np.array(att), np.array(imu)
        t = np.arange(max(att[0, 0], imu[0, 0]) + 1, min(att[-1, 0], imu[-1, 0]) - 1, 0.002)
        for ax, name in ((1, "roll"), (2, "pitch"), (3, "yaw")):
            a = np.interp(t, att[:, 0], att[:, ax])
            rms = lambda lag: float(np.sqrt(np.mean((a - np.interp(t - lag, imu[:, 0], imu[:, ax])) ** 2)))
            lags = np.arange(-0.06, 0.0601, 0.002)
            best = min(lags, key=rms)
            print(f"{os.path.basename(path)} {name:5s}: best delay {best * 1e3:+.0f} ms, "
                  f"RMS difference {rms(best):.4f} rad/s (at 0 ms {rms(0.0):.4f})")


if __name__ == "__main__":
    os.environ.setdefault("MAVLINK20", "1")
    main()
