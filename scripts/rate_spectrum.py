#!/usr/bin/env python3
"""Rate amplitude left by a flight at given frequencies: what a lock-in of one window sees.

Usage: rate_spectrum.py TRACE.csv [--from S] [--to S] [--window S] [--freqs 4,6,8,10,12,15,20]

TRACE.csv is a `mavftc bench --trace RUN` file (columns t_s, p_rad_s, q_rad_s, r_rad_s, …).
Over [from, to) the rates are cut into windows of `window` seconds; in each, the complex
amplitude at frequency f is 2·mean(w · x · e^(−2πift)) with a Hann window w normalised to mean 1
(so a sinusoid of amplitude A reads A, and the manoeuvre's low-frequency motion does not leak
in as it would through a rectangular window). Printed per axis and frequency: the RMS over the
windows of that amplitude (rad/s), i.e. the noise floor a dither at f would be read against.
Needs numpy (the project's .venv has it).
"""
import argparse

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("trace")
    ap.add_argument("--from", dest="t0", type=float, default=10.0)
    ap.add_argument("--to", dest="t1", type=float, default=60.0)
    ap.add_argument("--window", type=float, default=0.5)
    ap.add_argument("--freqs", default="4,6,8,10,12,15,20")
    a = ap.parse_args()
    d = np.genfromtxt(a.trace, delimiter=",", names=True)
    t = d["t_s"]
    m = (t >= a.t0) & (t < a.t1)
    dt = float(np.median(np.diff(t[m])))
    n = max(int(round(a.window / dt)), 2)
    w = np.hanning(n)
    w /= w.mean()
    freqs = [float(f) for f in a.freqs.split(",")]
    print(f"{a.trace}: {a.t0}-{a.t1} s, {a.window} s Hann windows; RMS amplitude (rad/s)")
    print("axis " + "".join(f"{f:>9.1f}Hz" for f in freqs))
    for ax in ("p_rad_s", "q_rad_s", "r_rad_s"):
        x, tt = d[ax][m], t[m]
        k = len(x) // n
        out = []
        for f in freqs:
            z = x * np.exp(-2j * np.pi * f * tt)
            amp = np.array([2 * (z[i * n:(i + 1) * n] * w).mean() for i in range(k)])
            out.append(float(np.sqrt(np.mean(np.abs(amp) ** 2))))
        print(f"{ax[0]:4s} " + "".join(f"{v:11.5f}" for v in out))


if __name__ == "__main__":
    main()
