#!/usr/bin/env python3
"""The half-authority aileron's gain, fitted by hand: slope and offset of the roll fault
estimate against the aileron command after the onset.

Usage: MAVLINK20=1 half_aileron_gain.py [--data DIR] [--airframe F]

Replays DIR/aileron_half.tlog (default ../shared/data/arduplane) with `mavftc replay --out`
and the airframe (default airframes/arduplane-plane.identified.toml), then fits, over windows
starting at the truth file's onset, f̂_p(t) = c + k · δ(t): f̂_p the trace's roll fault estimate
(rad/s², autopilot clock `sample_t_s`), δ the aileron command (SERVO_OUTPUT_RAW servo 1 through
the airframe's servo map, rad), raw or through the airframe's servo delay and lag. With the
aileron's roll column b (rad/s² per rad) a gain-and-offset fault gives k = (η − 1) b, so
η̂ = 1 + k / b; b is printed at V0, ρ0 and scheduled as the model does (× ρV²/(ρ0V0²), V from
VFR_HUD, ρ from SCALED_PRESSURE, window means). SIM_ENGINE_MUL = 0.5 is η = 0.5.
Needs numpy and pymavlink (the project's .venv has both).
"""
import argparse
import json
import os
import subprocess
import tempfile
import tomllib
from pathlib import Path

import numpy as np
from pymavlink import mavutil

REPO = Path(__file__).resolve().parent.parent


def lagged(ts, x, lag_s, delay_s):
    """First-order lag of a zero-order-held command, then shifted by the delay."""
    out, y = np.empty_like(x), x[0]
    for i in range(len(x)):
        if i > 0 and lag_s > 0:
            y += (1 - np.exp(-(ts[i] - ts[i - 1]) / lag_s)) * (x[i - 1] - y)
        elif lag_s <= 0:
            y = x[i]
        out[i] = y
    return ts + delay_s, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=str(REPO.parent / "shared/data/arduplane"))
    ap.add_argument("--airframe", default=str(REPO / "airframes/arduplane-plane.identified.toml"))
    ap.add_argument("--bin", default=str(REPO / "target/release/mavftc"))
    a = ap.parse_args()
    log = Path(a.data) / "aileron_half.tlog"
    truth = json.loads((Path(a.data) / "aileron_half.truth.json").read_text())["faults"][0]
    on, off = truth["onset_time_boot_ms"] / 1e3, truth["cleared_time_boot_ms"] / 1e3
    af = tomllib.loads(Path(a.airframe).read_text())
    n = af["normalised"]
    srf = next(s for s in af["surface"] if s["name"] == "aileron")
    b0, sv = srf["accel_rad_s2_per_rad"][0], srf["servo"]
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([a.bin, "replay", str(log), "--airframe", a.airframe, "--out", out],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        d = np.genfromtxt(Path(out) / "trace.csv", delimiter=",", names=True)
    t, fp = d["sample_t_s"], d["f_hat_p_rad_s2"]
    m = mavutil.mavlink_connection(str(log))
    servo, air, rho = [], [], []
    boot = 0.0
    while (x := m.recv_match(type=["SERVO_OUTPUT_RAW", "VFR_HUD", "SCALED_PRESSURE", "SYSTEM_TIME"])) is not None:
        k = x.get_type()
        if k == "SYSTEM_TIME":
            boot = x.time_boot_ms / 1e3
        elif k == "SERVO_OUTPUT_RAW":
            servo.append((x.time_usec / 1e6, x.servo1_raw))
        elif k == "VFR_HUD":
            air.append((boot, x.airspeed))
        else:
            rho.append((x.time_boot_ms / 1e3, x.press_abs * 100 / (287.05 * (x.temperature / 100 + 273.15))))
    servo, air, rho = np.array(servo), np.array(air), np.array(rho)
    half = (sv["max_us"] - sv["min_us"]) / 2
    delta = (servo[:, 1] - sv["trim_us"]) / half * sv["max_deflection_rad"] * (-1 if sv.get("reversed") else 1)
    v0, rho0 = n["reference_airspeed_m_s"], n["reference_density_kg_m3"]
    print(f"aileron roll column at V0 = {v0} m/s, rho0 = {rho0}: {b0:.1f} rad/s^2 per rad; onset {on:.3f} s")
    print("servo model        window (s after onset)   slope k   eta at V0   b scheduled   eta scheduled")
    for name, lag, dly in (("raw command", 0.0, 0.0), (f"lag {srf['lag_s']} delay {srf.get('delay_s', 0.0)}", srf["lag_s"], srf.get("delay_s", 0.0))):
        tl, dl = lagged(servo[:, 0], delta, lag, dly)
        dd = np.interp(t, tl, dl)
        for w in (0.5, 1.0, 1.6, off - on):
            k_ = (t >= on) & (t < on + w)
            c, k = np.linalg.lstsq(np.column_stack([np.ones(k_.sum()), dd[k_]]), fp[k_], rcond=None)[0]
            vm = float(np.mean(air[(air[:, 0] >= on) & (air[:, 0] < on + w), 1]))
            rm = float(np.mean(rho[(rho[:, 0] >= on) & (rho[:, 0] < on + w), 1])) if len(rho) else rho0
            b = b0 * rm * vm ** 2 / (rho0 * v0 ** 2)
            print(f"{name:18s} 0-{w:<20.2f} {k:8.1f}   {1 + k / b0:9.2f}   {b:11.1f}   {1 + k / b:13.2f}")


if __name__ == "__main__":
    os.environ.setdefault("MAVLINK20", "1")
    main()
