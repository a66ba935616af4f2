#!/usr/bin/env python3
"""Score one companion run against an ArduPlane SITL flight's truth.

    score.py DIR        (DIR holds truth.json, companion.json, driver.tlog; writes score.json)

Inputs: the driver's truth (`truth.json`: fault onset / clearing in the autopilot's
`time_boot_ms`), the companion's run summary (`companion.json`, from `mavftc run
--summary-json`: `detections[].sample_t_s` = autopilot time of the gyro sample at which a fault
was declared, s; `blamed`), and the driver's tlog (ATTITUDE, rad, NED Euler ZYX).
Outputs (`score.json`, and `row()` for a table):
- `false_alarms`: declarations outside every fault's window [PARAM_SET sent, cleared +
  `SETTLE_S`] — boot to end, on the ground included;
- per fault: `detect_delay_ms` (first declaration in the window minus the onset = the
  PARAM_VALUE echo time; negative = between send and echo), `blamed`, `blame_ok` (the truth's
  element named in the blame), `attitude_change_deg` (largest rotation angle between the
  ATTITUDE at the onset and any ATTITUDE up to the detection, deg), roll / pitch changes;
- `stream`: the companion's gyro samples, its rate over the flight (Hz), stream acks.
Contracts: pure function of the three files; a missing file gives a score with `error`.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

SETTLE_S = 10.0  # a declaration this long after the clearing still belongs to the fault
BLAME = {"aileron": r"aileron", "elevator": r"elevator", "rudder": r"rudder",
         "gyro_x": r"gyro[ _]?(p|x|roll)\b", "gyro_y": r"gyro[ _]?(q|y|pitch)\b",
         "gyro_z": r"gyro[ _]?(r|z|yaw)\b"}


def attitudes(tlog: Path) -> list[tuple[int, float, float, float]]:
    """(time_boot_ms, roll, pitch, yaw rad) of every autopilot ATTITUDE in the tlog."""
    from pymavlink import mavutil

    out = []
    m = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    while True:
        msg = m.recv_match(type="ATTITUDE")
        if msg is None:
            break
        if msg.get_srcComponent() == 1:
            out.append((msg.time_boot_ms, msg.roll, msg.pitch, msg.yaw))
    return out


def quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def rotation_deg(a, b) -> float:
    dot = abs(sum(x * y for x, y in zip(quat(*a), quat(*b))))
    return math.degrees(2 * math.acos(min(1.0, dot)))


def attitude_change(att, onset_ms: int, until_ms: int) -> dict:
    before = [s for s in att if s[0] <= onset_ms]
    during = [s for s in att if onset_ms < s[0] <= until_ms]
    if not before:
        return {"attitude_change_deg": None}
    ref = before[-1][1:]
    wrap = lambda x: (x + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
    return {
        "attitude_change_deg": round(max([0.0] + [rotation_deg(ref, s[1:]) for s in during]), 2),
        "roll_change_deg": round(max([0.0] + [abs(math.degrees(wrap(s[1] - ref[0])))
                                              for s in during]), 2),
        "pitch_change_deg": round(max([0.0] + [abs(math.degrees(s[2] - ref[1]))
                                               for s in during]), 2),
    }


def score_fault(f: dict, dets: list[dict], att) -> dict:
    lo = f.get("param_set_sent_time_boot_ms", f["onset_time_boot_ms"])
    hi = f["cleared_time_boot_ms"] + SETTLE_S * 1000
    mine = [d for d in dets if lo <= d["t_ms"] <= hi]
    out = {"element": f["element"], "kind": f["kind"], "onset_time_boot_ms": f["onset_time_boot_ms"],
           "detected": bool(mine)}
    if not mine:
        out.update(attitude_change(att, f["onset_time_boot_ms"], f["cleared_time_boot_ms"]))
        out["attitude_change_note"] = "no detection: change up to the clearing"
        return out
    first = mine[0]
    out.update({"detect_time_boot_ms": first["t_ms"],
                "detect_delay_ms": first["t_ms"] - f["onset_time_boot_ms"],
                "blamed": first["blamed"],
                "blame_ok": bool(re.search(BLAME[f["element"]], first["blamed"], re.I))})
    out.update(attitude_change(att, f["onset_time_boot_ms"], first["t_ms"]))
    return out


def in_window(t_ms: int, faults: list[dict]) -> bool:
    return any(f.get("param_set_sent_time_boot_ms", f["onset_time_boot_ms"]) <= t_ms
               <= f["cleared_time_boot_ms"] + SETTLE_S * 1000 for f in faults)


def score(d: Path) -> dict:
    try:
        truth = json.loads((d / "truth.json").read_text())
        comp = json.loads((d / "companion.json").read_text())
    except (OSError, ValueError) as e:
        return {"error": f"missing or bad input: {e}"}
    dets = [{"t_ms": int(round(x["sample_t_s"] * 1000)), "blamed": x.get("blamed", "")}
            for x in comp.get("detections", [])]
    faults = [f for f in truth.get("faults", []) if "cleared_time_boot_ms" in f]
    att = attitudes(d / "driver.tlog") if (d / "driver.tlog").exists() else []
    c = comp.get("counters", {})
    end_s = max(1e-3, truth.get("end_time_boot_ms", 0) / 1000)
    out = {
        "false_alarms": [x for x in dets if not in_window(x["t_ms"], faults)],
        "faults": [score_fault(f, dets, att) for f in faults],
        "declarations": len(dets), "faults_declared": c.get("faults_declared"),
        "final_state": comp.get("final_state"),
        "stream": {"gyro_samples": c.get("gyro_samples"),
                   "gyro_rate_hz": round(c.get("gyro_samples", 0) / end_s, 1),
                   "interval_acks_accepted": c.get("interval_acks_accepted"),
                   "interval_acks_refused": c.get("interval_acks_refused"),
                   "gap_resets": c.get("gap_resets"), "telemetry_losses": c.get("telemetry_losses")},
        "setpoints_sent": c.get("setpoints_sent"),
        "flight_error": truth.get("error"),
        "airborne_s": round((truth.get("end_time_boot_ms", 0)
                             - truth.get("takeoff_time_boot_ms", 0)) / 1000, 1),
    }
    if truth.get("faults") and not faults:
        out["error"] = "a fault was injected but never cleared"
    return out


HEADER = (f"{'flight':<22} {'fault':<18} {'FA':>3} {'delay ms':>9} {'blamed':<26} "
          f"{'ok':<3} {'att deg':>7} {'gyro Hz':>7} {'air s':>6}")


def row(name: str, s: dict) -> str:
    fa = len(s.get("false_alarms", []))
    hz = s.get("stream", {}).get("gyro_rate_hz", "-")
    air = s.get("airborne_s", "-")
    if not s.get("faults"):
        return f"{name:<22} {'none':<18} {fa:>3} {'-':>9} {'-':<26} {'-':<3} {'-':>7} {hz:>7} {air:>6}"
    lines = []
    for f in s["faults"]:
        delay = f.get("detect_delay_ms", "miss")
        ok = {True: "yes", False: "NO"}.get(f.get("blame_ok"), "-")
        att = f.get("attitude_change_deg")
        lines.append(f"{name:<22} {f['kind'] + ' ' + f['element']:<18} {fa:>3} {delay!s:>9} "
                     f"{str(f.get('blamed', '-'))[:26]:<26} {ok:<3} {att!s:>7} {hz:>7} {air:>6}")
    return "\n".join(lines)


def main(argv) -> int:
    d = Path(argv[1])
    s = score(d)
    (d / "score.json").write_text(json.dumps(s, indent=1))
    print(HEADER)
    print(row(d.name, s))
    return 0 if "error" not in s else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
