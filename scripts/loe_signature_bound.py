#!/usr/bin/env python3
"""How large an effectiveness loss's signature is against the detector's floor, per arena run.

Usage: loe_signature_bound.py SUITE.toml [--set k=v ...] [--window S]

For every `loe` and `float` fault run of the suite (its runs.csv from `mavftc bench --suite
SUITE --methods rbf --out DIR`, run first), the run is traced (`--trace RUN`) and the fault's
own moment is computed from the trace: s(t) = (1 − η) B_j δ_j(t) (rad/s², body FRD; float:
η = 0), B_j the shipped seed-000 airframe's column at its reference flight condition, δ_j the
surface position the diagnoser sees (`u{j}_rad`). An alarm needs ‖f̂‖ above the threshold, and
‖f̂‖ ≤ ‖f̂_nominal‖ + ‖s‖, so a run can only be detected where ‖s‖ exceeds the headroom
threshold − ‖f̂‖ the detector had; the headroom is taken as the 5th percentile of
`threshold − f_norm` over the 2 s before the onset (nominal flight, its smaller values). Printed
per category: how many runs have max‖s‖ over [onset, onset + window] above that headroom — an
upper bound on what a detector judging ‖f̂‖ pointwise against that floor can see, whatever its
delay, as long as the headroom after the onset is like the one before —, how many were
detected, and the medians of the peak signature, the headroom and the floor (the mean
threshold over the same 2 s). Every run's figures (also the signature's RMS, the surface's RMS
deflection after the onset, ‖f̂‖ before it and the run's turbulence) go to
OUT/signature_bound.csv.
Deterministic (the suite's seeds). Needs numpy (the project's .venv has it).
"""
import argparse
import csv
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def b_matrix() -> np.ndarray:
    af = tomllib.loads((REPO / "sitl/airframes/cao2019.toml").read_text())
    m, g, f = af["mass"], af["geometry"], af["flight"]
    qbar = 0.5 * f["air_density_kg_m3"] * f["airspeed_m_s"] ** 2
    s, b, c = g["wing_area_m2"], g["wing_span_m"], g["mean_chord_m"]
    inertia = np.array([[m["ixx_kg_m2"], 0, m["ixz_kg_m2"]], [0, m["iyy_kg_m2"], 0],
                        [m["ixz_kg_m2"], 0, m["izz_kg_m2"]]])
    cols = []
    for srf in af["surface"]:
        mom = qbar * s * np.array([b * srf["cl_per_rad"], c * srf["cm_per_rad"], b * srf["cn_per_rad"]])
        cols.append(np.linalg.solve(inertia, mom))
    return np.array(cols).T


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("suite")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--window", type=float, default=2.0)
    ap.add_argument("--bin", default=str(REPO / "target/release/mavftc"))
    ap.add_argument("--out", default="/tmp/loe_signature_bound")
    a = ap.parse_args()
    sets = sum((["--set", s] for s in a.set), [])
    base = [a.bin, "bench", "--suite", a.suite, "--methods", "rbf", "--out", a.out] + sets
    subprocess.run(base, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    B = b_matrix()
    rows = [r for r in csv.DictReader(open(Path(a.out) / "runs.csv")) if r["kind"] in ("loe", "float")]
    stats, per_run = {}, []
    for r in rows:
        run, j, on = r["run"], int(r["element"]), float(r["onset_s"])
        eta = 1.0 - float(r["magnitude"]) if r["kind"] == "loe" else 0.0
        subprocess.run(base + ["--trace", run], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        d = np.genfromtxt(Path(a.out) / f"trace_{run}_rbf.csv", delimiter=",", names=True)
        t = d["t_s"]
        after = (t >= on) & (t < on + a.window)
        before = (t >= on - 2.0) & (t < on)
        sig = (1.0 - eta) * np.abs(d[f"u{j}_rad"][after])[:, None] * np.linalg.norm(B[:, j])
        peak = float(sig.max()) if sig.size else 0.0
        thr, fn = d["threshold"][before], d["f_norm"][before]
        ok = np.isfinite(thr) & np.isfinite(fn)
        floor = float(np.mean(thr[ok])) if ok.any() else float("inf")
        head = float(np.percentile((thr - fn)[ok], 5)) if ok.any() else float("inf")
        cat = r["kind"] if r["kind"] == "float" else ("loe50" if float(r["magnitude"]) >= 0.5 else "loe20")
        stats.setdefault(cat, []).append((peak, floor, r["detected"] == "1", head))
        per_run.append({
            "run": run, "category": cat, "element": j, "turbulence_w20_m_s": r["turbulence_w20_m_s"],
            "peak_signature_rad_s2": f"{peak:.4f}",
            "rms_signature_rad_s2": f"{float(np.sqrt(np.mean(sig ** 2))) if sig.size else 0.0:.4f}",
            "rms_deflection_rad": f"{float(np.sqrt(np.mean(d[f'u{j}_rad'][after] ** 2))):.4f}",
            "f_norm_before_rad_s2": f"{float(np.mean(fn[ok])) if ok.any() else float('nan'):.4f}",
            "floor_rad_s2": f"{floor:.4f}", "headroom_rad_s2": f"{head:.4f}",
            "detected": r["detected"],
        })
    with open(Path(a.out) / "signature_bound.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(per_run[0]) if per_run else ["run"])
        w.writeheader()
        w.writerows(per_run)
    print(f"suite {a.suite}, window {a.window} s after onset; |B_j| from sitl/airframes/cao2019.toml")
    print("category  runs  signature>headroom  detected  median: peak signature  headroom  floor (rad/s^2)")
    for cat, v in sorted(stats.items()):
        peak = np.array([x[0] for x in v])
        floor = np.array([x[1] for x in v])
        head = np.array([x[3] for x in v])
        print(f"{cat:8s}  {len(v):4d}  {int((peak > head).sum()):18d}  {sum(x[2] for x in v):8d}"
              f"  {np.median(peak):22.3f}  {np.median(head):8.3f}  {np.median(floor):5.3f}")
    print(f"per run: {Path(a.out) / 'signature_bound.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
