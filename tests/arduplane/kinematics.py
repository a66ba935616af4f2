"""Kinematic consistency of an ArduPlane tlog: the accelerometer's lateral and normal specific
force against what the gyro, the airspeed and the autopilot's attitude predict.

    kinematics.py LOG.tlog [TAU_S]

For a fixed wing flying at airspeed V along its body x axis (α, β small, steady wind), the
specific force in body FRD is f_y = r V − g sinφ cosθ and f_z = −q V − g cosφ cosθ (m/s²). With
φ, θ from ATTITUDE (the EKF), r, q from HIGHRES_IMU and V from VFR_HUD, the residual e = f_meas −
f_pred is low-passed (TAU_S, default 0.5 s) and summarised over the armed flight above 15 m/s
(before the fault's onset when the log has a `.truth.json`), and printed at 0-3 s after the
onset. A gyro bias on p leaves f_pred wrong only as the EKF's roll drifts from the true bank.
Figures in the README ("ArduPlane", Next). Reads the log with pymavlink; prints only.
"""
import json
import sys

import numpy as np
from pymavlink import mavutil

G = 9.80665


def load(path):
    m = mavutil.mavlink_connection(path, dialect="ardupilotmega")
    last, rows = {}, []
    while True:
        msg = m.recv_match()
        if msg is None:
            break
        ty = msg.get_type()
        last[ty] = msg
        if ty == "HIGHRES_IMU" and "ATTITUDE" in last and "VFR_HUD" in last:
            a, hb = last["ATTITUDE"], last.get("HEARTBEAT")
            armed = hb is not None and (hb.base_mode & 128) != 0
            rows.append((msg.time_usec / 1e6, msg.yacc, msg.zacc, msg.ygyro, msg.zgyro,
                         a.roll, a.pitch, last["VFR_HUD"].airspeed, armed))
    return np.array(rows, dtype=float)


def lowpass(t, x, tau):
    y, s = np.zeros_like(x), x[0]
    for i in range(len(x)):
        dt = t[i] - t[i - 1] if i else 0.0
        s += min(1.0, dt / tau) * (x[i] - s)
        y[i] = s
    return y


def main(argv):
    path = argv[1]
    tau = float(argv[2]) if len(argv) > 2 else 0.5
    t, fy, fz, q, r, phi, th, v, armed = load(path).T
    ey = lowpass(t, fy - (r * v - G * np.sin(phi) * np.cos(th)), tau)
    ez = lowpass(t, fz - (-q * v - G * np.cos(phi) * np.cos(th)), tau)
    onset = None
    try:
        with open(path.replace(".tlog", ".truth.json")) as f:
            faults = json.load(f).get("faults", [])
        onset = faults[0]["onset_time_boot_ms"] / 1e3 if faults else None
    except OSError:
        pass
    sel = (armed > 0) & (v > 15)
    if onset is not None:
        sel &= t < onset
    for name, e in (("e_y", ey), ("e_z", ez)):
        p50, p99, mx = np.percentile(np.abs(e[sel]), [50, 99, 100])
        print(f"{name} m/s2 nominal |e| p50 {p50:.2f} p99 {p99:.2f} max {mx:.2f}")
    if onset is not None:
        for d in (0, 0.5, 1, 1.5, 2, 3):
            i = np.searchsorted(t, onset + d)
            print(f"onset +{d:.1f} s: e_y {ey[i]:+.2f} e_z {ez[i]:+.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
