#!/usr/bin/env python3
"""Score one companion run against a PX4 SITL flight's truth.

    score.py DIR        (DIR holds truth.json and companion.json; writes score.json)

Inputs: the driver's truth (`truth.json`, PX4 `time_boot_ms`: take-off, RTL, disarm, faults'
`onset_ms`), the companion's run summary (`companion.json`, `mavftc run --summary-json`:
`detections[].sample_t_s` = PX4 time of the gyro sample at which a fault was declared, s;
`blamed`; counters). Outputs (`score.json`, and `row()` for a table):
- `false_alarms`: declarations before the first fault's onset (all of them in a nominal
  flight), boot to the end of the run, on the ground included;
- `after_fault`: declarations at or after an onset, with `blamed_element` true when the blame
  names a control surface or a gyro (a thrust loss must not be blamed on either);
- `flight_s` (take-off command to disarm, or to the end), stream figures (gyro samples and
  rate, stream requests accepted / refused), message counts, setpoints sent.
- `offboard` (a flight with an OFFBOARD segment, from `companion.tlog` too): the rate-tracking
  RMSE (rad/s, per axis and overall) between the companion's SET_ATTITUDE_TARGET body rates
  and the gyro (HIGHRES_IMU of the sample each setpoint answers) from `TRACK_SKIP_S` after
  PX4 entered OFFBOARD to the freeze; the time from the companion's last setpoint before the
  freeze to PX4 leaving OFFBOARD (`last_setpoint_to_exit_s`, PX4 clock), the failsafe mode,
  and whether the companion reported the departure (its STATUSTEXT in companion.err).
- `mode_changes` (from `companion.tlog`): each flight-mode change of PX4 with the PX4 time
  (ms, the last HIGHRES_IMU before it) at which CURRENT_MODE and HEARTBEAT first showed it,
  and `mode_lead_s`, the median of HEARTBEAT's lag behind CURRENT_MODE (how much sooner the
  companion's flight-phase gate knows of a mode change through CURRENT_MODE).
Contracts: pure function of the files; a missing file gives a score with `error`.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

TRACK_SKIP_S = 2.0  # the entry transient into OFFBOARD is not tracking
ELEMENT = re.compile(r"aileron|elevator|rudder|elevon|vtail|flap|spoiler|gyro", re.I)


def offboard(d: Path, truth: dict) -> dict:
    """The OFFBOARD figures (see the module doc)."""
    import math
    import os

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    t_on, t_freeze = truth["offboard_ms"] + TRACK_SKIP_S * 1000, truth["companion_frozen_ms"]
    gyro, sp, last_sp = {}, [], None
    m = mavutil.mavlink_connection(str(d / "companion.tlog"))
    while True:
        x = m.recv_match(type=["HIGHRES_IMU", "SET_ATTITUDE_TARGET"])
        if x is None:
            break
        if x.get_type() == "HIGHRES_IMU":
            gyro[int(x.time_usec // 1000)] = (x.xgyro, x.ygyro, x.zgyro)
        else:
            if x.time_boot_ms <= t_freeze:
                last_sp = x.time_boot_ms
            if t_on <= x.time_boot_ms <= t_freeze:
                sp.append((x.time_boot_ms, x.body_roll_rate, x.body_pitch_rate,
                           x.body_yaw_rate))
    err = [[s[i + 1] - gyro[s[0]][i] for i in range(3)] for s in sp if s[0] in gyro]
    rms = [math.sqrt(sum(e[i] ** 2 for e in err) / len(err)) if err else None for i in range(3)]
    left = truth.get("offboard_left_ms")
    text = (d / "companion.err").read_text(errors="replace") if (d / "companion.err").exists() else ""
    return {
        "tracking_samples": len(err),
        "tracking_rmse_rad_s": [round(r, 4) if r is not None else None for r in rms],
        "tracking_rmse_all_rad_s": (round(math.sqrt(sum(r * r for r in rms) / 3), 4)
                                    if err else None),
        "segment_s": round((t_freeze - t_on) / 1000, 1),
        "last_setpoint_ms": last_sp,
        "last_setpoint_to_exit_s": (round((left - last_sp) / 1000, 2)
                                    if left is not None and last_sp is not None else None),
        "failsafe_mode": truth.get("offboard_failsafe_mode"),
        "asked_for_offboard": "asking for OFFBOARD" in text,
        "reported_exit": "left OFFBOARD" in text,
    }


def current_mode_of(x) -> int | None:
    """`custom_mode` of a CURRENT_MODE (decoded by pymavlink's `all` dialect, mavutil's
    default; None for any other message)."""
    return x.custom_mode if x.get_type() == "CURRENT_MODE" else None


def mode_changes(tlog: Path) -> dict:
    """The `mode_changes` figures (see the module doc)."""
    import os
    import statistics

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(str(tlog))
    t_ms, last = 0, {"HEARTBEAT": None, "CURRENT_MODE": None}
    changed: dict[str, list[tuple[int, int]]] = {"HEARTBEAT": [], "CURRENT_MODE": []}
    while True:
        x = m.recv_match()
        if x is None:
            break
        kind = x.get_type()
        if kind == "HIGHRES_IMU":
            t_ms = int(x.time_usec // 1000)
            continue
        if kind == "HEARTBEAT" and x.get_srcComponent() == 1 and x.autopilot == 12:
            mode = x.custom_mode
        elif (cm := current_mode_of(x)) is not None:
            mode = cm
        else:
            continue
        if last[kind] is not None and last[kind] != mode:
            changed[kind].append((t_ms, mode))
        last[kind] = mode
    hb, cm = changed["HEARTBEAT"], changed["CURRENT_MODE"]
    out = []
    for i, (t_hb, mode) in enumerate(hb):
        lo = hb[i - 1][0] if i else -1
        hi = hb[i + 1][0] if i + 1 < len(hb) else float("inf")
        t_cm = next((t for t, k in cm if k == mode and lo < t < hi), None)
        out.append({"mode": hex(mode), "heartbeat_ms": t_hb, "current_mode_ms": t_cm})
    leads = [(c["heartbeat_ms"] - c["current_mode_ms"]) / 1000 for c in out
             if c["current_mode_ms"] is not None]
    return {"changes": out, "current_mode_only": len(cm) - len(leads),
            "mode_lead_s": round(statistics.median(leads), 3) if leads else None}


def score(d: Path) -> dict:
    try:
        truth = json.loads((d / "truth.json").read_text())
        comp = json.loads((d / "companion.json").read_text())
    except (OSError, ValueError) as e:
        return {"error": f"missing or bad input: {e}"}
    dets = [{"t_ms": int(round(x["sample_t_s"] * 1000)), "blamed": x.get("blamed", "")}
            for x in comp.get("detections", [])]
    onsets = [f["onset_ms"] for f in truth.get("faults", [])]
    first = min(onsets) if onsets else None
    fa = [x for x in dets if first is None or x["t_ms"] < first]
    after = [dict(x, blamed_element=bool(ELEMENT.search(x["blamed"])))
             for x in dets if first is not None and x["t_ms"] >= first]
    c = comp.get("counters", {})
    end_ms = truth.get("end_ms", 0)
    flight_end = truth.get("disarmed_ms", end_ms)
    out = {
        "false_alarms": fa,
        "after_fault": after,
        "fault_blamed_on_element": any(x["blamed_element"] for x in after),
        "faults": truth.get("faults", []),
        "declarations": len(dets), "faults_declared": c.get("faults_declared"),
        "final_state": comp.get("final_state"),
        "detector_gate": comp.get("detector_gate"),
        "stream": {"gyro_samples": c.get("gyro_samples"),
                   "gyro_rate_hz": round(c.get("gyro_samples", 0) / max(1e-3, end_ms / 1000), 1),
                   "interval_acks_accepted": c.get("interval_acks_accepted"),
                   "interval_acks_refused": c.get("interval_acks_refused"),
                   "streams_granted": c.get("streams_granted"),
                   "gap_resets": c.get("gap_resets"),
                   "telemetry_losses": c.get("telemetry_losses")},
        "messages_in": comp.get("messages_in"), "messages_out": comp.get("messages_out"),
        "setpoints_sent": c.get("setpoints_sent"),
        "flight_error": truth.get("error"),
        "landed": "disarmed_ms" in truth,
        "flight_s": round((flight_end - truth.get("takeoff_ms", 0)) / 1000, 1),
        "run_s": round(end_ms / 1000, 1),
    }
    if (d / "companion.tlog").exists():
        out["mode_changes"] = mode_changes(d / "companion.tlog")
    if "companion_frozen_ms" in truth and (d / "companion.tlog").exists():
        out["offboard"] = offboard(d, truth)
    return out


HEADER = (f"{'flight':<16} {'FA':>3} {'after':>5} {'blamed elem':<11} {'gyro Hz':>7} "
          f"{'acks ok/no':>10} {'flight s':>8} {'landed':<6} {'msgs in':>8} {'mode lead s':>11}")


def row(name: str, s: dict) -> str:
    if "error" in s:
        return f"{name:<16} error: {s['error']}"
    st = s["stream"]
    acks = f"{st['interval_acks_accepted']}/{st['interval_acks_refused']}"
    blamed = ("yes" if s["fault_blamed_on_element"] else "no") if s["faults"] else "-"
    return (f"{name:<16} {len(s['false_alarms']):>3} {len(s['after_fault']):>5} {blamed:<11} "
            f"{st['gyro_rate_hz']:>7} {acks:>10} {s['flight_s']:>8} "
            f"{'yes' if s['landed'] else 'no':<6} {s['messages_in']!s:>8} "
            f"{s.get('mode_changes', {}).get('mode_lead_s')!s:>11}")


def main(argv) -> int:
    d = Path(argv[1])
    s = score(d)
    (d / "score.json").write_text(json.dumps(s, indent=1))
    print(HEADER)
    print(row(d.name, s))
    return 0 if "error" not in s else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
