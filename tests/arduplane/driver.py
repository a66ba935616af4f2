#!/usr/bin/env python3
"""Test driver for ArduPilot's ArduPlane SITL: boot, arm, take off, loiter, inject one fault,
optionally cruise / return / land, and write a truth file like `../shared/data/arduplane`'s.

Run it inside the SITL's namespace (see run_flight.py), as the first client of SERIAL0:

    driver.py --fault aileron_hardover --seed 3 --duration 120 --truth T.json --tlog D.tlog

Inputs: the SITL on `--connect` (default tcp:127.0.0.1:5760); the flight plan from the options.
Outputs: `--truth` JSON (times in the autopilot's `time_boot_ms`, simulated time; fields as the
shared truth files, plus `seed`, `fault_drawn_s_after_takeoff`, `landed_time_boot_ms`) and
`--tlog` (everything this link received). Exit 0 when the plan was flown, 1 on DriverError.
Contracts: every time in the plan is vehicle time (so any `--speedup` flies the same plan); the
fault onset is drawn by `random.Random(seed)` uniformly within `--fault-window` (s after the
take-off), never a fixed instant; onset = the vehicle time at which the injecting PARAM_SET's
echo arrived (the change acts between send and echo: `onset_uncertainty_ms`). Units: s, ms,
m, m/s, rad/s (gyro bias), deg (wind direction it comes from).
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys

from landing import land
from vehicle import MODES, MAV_CMD_COMPONENT_ARM_DISARM, DriverError, Vehicle

# kind -> (truth kind, element, servo, fault params in write order, clearing params, hold s)
FAULTS = {
    "aileron_hardover": ("hard_over", "aileron", 1, [("SIM_ENGINE_MUL", 0.0), ("SIM_ENGINE_FAIL", 1)],
                         [("SIM_ENGINE_FAIL", 0)], 2.0),
    "elevator_hardover": ("hard_over", "elevator", 2, [("SIM_ENGINE_MUL", 0.0), ("SIM_ENGINE_FAIL", 2)],
                          [("SIM_ENGINE_FAIL", 0)], 1.5),
    "rudder_hardover": ("hard_over", "rudder", 4, [("SIM_ENGINE_MUL", 0.0), ("SIM_ENGINE_FAIL", 8)],
                        [("SIM_ENGINE_FAIL", 0)], 3.0),
    "aileron_half": ("half_authority", "aileron", 1, [("SIM_ENGINE_MUL", 0.5), ("SIM_ENGINE_FAIL", 1)],
                     [("SIM_ENGINE_FAIL", 0)], 15.0),
}
for _axis in "xyz":
    FAULTS[f"gyro_bias_{_axis}"] = (
        "gyro_bias", f"gyro_{_axis}", None,
        [(f"SIM_GYR{i}_BIAS_{_axis.upper()}", None) for i in (1, 2, 3)],
        [(f"SIM_GYR{i}_BIAS_{_axis.upper()}", 0.0) for i in (1, 2, 3)], 20.0)

# Streams this link asks for (message id, Hz): attitude for scoring, the rest for the plan.
STREAMS = {"ATTITUDE": (30, 40.0), "GLOBAL_POSITION_INT": (33, 10.0), "VFR_HUD": (74, 10.0),
           "NAV_CONTROLLER_OUTPUT": (62, 10.0), "SYS_STATUS": (1, 2.0), "SYSTEM_TIME": (2, 2.0)}
# --streams record: what a replay of the companion needs, small enough to keep (< 2 MB for a
# 5 min flight): the fast group at 40 Hz without HIGHRES_IMU (ATTITUDE carries the rates).
STREAMS_RECORD = {"ATTITUDE": (30, 40.0), "SERVO_OUTPUT_RAW": (36, 40.0), "VFR_HUD": (74, 10.0),
                  "PID_TUNING": (194, 5.0), "GLOBAL_POSITION_INT": (33, 4.0),
                  "NAV_CONTROLLER_OUTPUT": (62, 2.0), "EKF_STATUS_REPORT": (193, 2.0),
                  "SCALED_PRESSURE": (29, 2.0), "SYS_STATUS": (1, 2.0), "SYSTEM_TIME": (2, 2.0)}


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--connect", default="tcp:127.0.0.1:5760")
    p.add_argument("--fault", default="none", choices=["none", *FAULTS])
    p.add_argument("--gyro-bias", type=float, default=0.1, help="rad/s (gyro_bias_* faults)")
    p.add_argument("--fault-window", default="45,75",
                   help="LO,HI: onset drawn uniformly in [LO, HI] s after take-off")
    p.add_argument("--fault-hold", type=float, help="s the fault stays (default per kind)")
    p.add_argument("--wind", default="0,0,0", help="SPD,DIR,TURB: m/s, deg (from), m/s")
    p.add_argument("--takeoff-alt", type=float, default=120.0, help="TKOFF_ALT, m")
    p.add_argument("--duration", type=float, default=180.0,
                   help="s of flight after take-off before the landing (or the end)")
    p.add_argument("--cruise-at", type=float, help="s after take-off to switch to CRUISE")
    p.add_argument("--rtl-at", type=float, help="s after take-off to switch to RTL")
    p.add_argument("--guided-at", type=float, help="s after take-off to switch to GUIDED")
    p.add_argument("--guided-probe-deg", type=float,
                   help="after GUIDED: the driver sends SET_ATTITUDE_TARGET roll DEG (pitch 5 deg) "
                        "for 8 s and records whether ArduPlane flies it (no companion commanding)")
    p.add_argument("--land", action="store_true", help="land by an AUTO mission at the end")
    p.add_argument("--streams", choices=["test", "record"], default="test",
                   help="this link's streams; record also downloads every parameter first")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="extra parameter written before arming (repeatable)")
    p.add_argument("--truth", required=True)
    p.add_argument("--tlog")
    p.add_argument("--speed-factor", type=float, default=3.0,
                   help="wall s allowed per simulated s in any wait (stall guard)")
    return p.parse_args(argv)


class Flight:
    """One flight: the plan's steps, each recording what it did into `truth`."""

    def __init__(self, v: Vehicle, a):
        self.v, self.a = v, a
        spd, dirn, turb = (float(x) for x in a.wind.split(","))
        self.truth = {"autopilot": "ArduPlane SITL, built-in plane model", "seed": a.seed,
                      "wind": {"speed_mps": spd, "dir_deg": dirn, "turb_mps": turb},
                      "takeoff_target_alt_m": a.takeoff_alt, "streams_requested": {},
                      "mode_changes": [], "faults": [], "statustext": [],
                      "ground_impact_time_boot_ms": None}
        self.takeoff_ms: int | None = None

    def log(self, text: str) -> None:
        print(f"driver [{self.v.t_ms / 1000:8.3f} s] {text}", file=sys.stderr, flush=True)

    def mode(self, name: str) -> None:
        r = self.v.set_mode(name)
        self.truth["mode_changes"].append({"time_boot_ms": self.v.t_ms, "mode": name, "ack": r})
        self.log(f"mode {name} (ack {r})")

    def setup(self) -> None:
        v, a = self.v, self.a
        v.wait(lambda: v.heartbeat, 60, "the autopilot's heartbeat")
        v.wait(lambda: v.t_ms > 0, 30, "a timestamped message")
        if a.streams == "record":
            self.download_params()
        for name, (mid, hz) in (STREAMS_RECORD if a.streams == "record" else STREAMS).items():
            self.truth["streams_requested"][name] = {"requested_hz": hz,
                                                     "ack": v.request_stream(mid, hz)}
        spd, dirn, turb = (self.truth["wind"][k] for k in ("speed_mps", "dir_deg", "turb_mps"))
        writes = [("GCS_PID_MASK", 7), ("TKOFF_ALT", a.takeoff_alt), ("SIM_WIND_SPD", spd),
                  ("SIM_WIND_DIR", dirn), ("SIM_WIND_TURB", turb)]
        if a.land:  # disarm 5 s after the touch-down instead of 20 s
            writes.append(("LAND_DISARMDELAY", 5))
        writes += [(kv.split("=")[0], float(kv.split("=")[1])) for kv in a.param]
        for name, value in writes:
            v.set_param(name, value)
        self.truth["sched_loop_rate_hz"] = v.get_param("SCHED_LOOP_RATE")
        self.log(f"set up: {writes}; SCHED_LOOP_RATE {self.truth['sched_loop_rate_hz']}")

    def download_params(self) -> None:
        """PARAM_REQUEST_LIST, then wait until param_count values arrived (bounded)."""
        v = self.v
        v.m.mav.param_request_list_send(v.m.target_system, 1)
        v.wait(lambda: "PARAM_VALUE" in v.last, 10, "the parameter list")
        count = v.last["PARAM_VALUE"].param_count
        v.wait(lambda: len(v.params) >= count, 60, f"{count} parameters")
        self.log(f"downloaded {len(v.params)} parameters")

    def arm_and_take_off(self) -> None:
        v = self.v
        self.mode("TAKEOFF")
        next_try = v.t_ms
        while not v.armed:  # pre-arm checks take ~20-25 s after boot: retry every 1.5 s
            if v.t_ms >= next_try:
                v.command(MAV_CMD_COMPONENT_ARM_DISARM, 1)
                next_try = v.t_ms + 1500
            if v.t_ms > 120_000:
                raise DriverError("not armed 120 s after boot")
            v.pump()
        # HEARTBEAT comes at 1 Hz: the "Throttle armed" text dates the arming closer.
        texts = [t for t, s in v.texts if "Throttle armed" in s]
        self.truth["armed_time_boot_ms"] = texts[0] if texts else v.t_ms
        self.log("armed")
        launched = lambda: next((t for t, s in v.texts if "Triggered AUTO" in s), None)  # noqa: E731
        climbing = lambda: (v.rel_alt_m() or 0) > 5  # noqa: E731
        v.wait(lambda: launched() or climbing(), 30, "the launch")
        self.takeoff_ms = launched() or v.t_ms
        self.truth["takeoff_time_boot_ms"] = self.takeoff_ms
        v.wait(lambda: (v.rel_alt_m() or 0) > 0.9 * self.a.takeoff_alt, 90, "take-off altitude")
        self.log(f"at {v.rel_alt_m():.1f} m")
        v.listeners.append(self.on_ground_impact)
        self.mode("LOITER")

    def on_ground_impact(self, msg) -> None:
        """Until the landing: the simulator's "SIM Hit ground" ends the flight (DriverError)."""
        if msg.get_type() == "STATUSTEXT" and str(msg.text).startswith("SIM Hit ground"):
            self.truth["ground_impact_time_boot_ms"] = self.v.t_ms
            raise DriverError(f"ground impact at {self.v.t_ms} ms: {msg.text}")

    def after_takeoff_ms(self, s: float) -> int:
        return int(self.takeoff_ms + s * 1000)

    def plan(self) -> list[tuple[int, str, str]]:
        """(time_boot_ms, action, argument) steps after the take-off, in time order."""
        a, steps = self.a, []
        for at, mode in ((a.cruise_at, "CRUISE"), (a.rtl_at, "RTL"), (a.guided_at, "GUIDED")):
            if at is not None:
                steps.append((self.after_takeoff_ms(at), "mode", mode))
        if a.fault != "none":
            lo, hi = (float(x) for x in a.fault_window.split(","))
            if not 0 <= lo <= hi < a.duration:
                raise DriverError(f"--fault-window {a.fault_window} must lie within "
                                  f"[0, --duration {a.duration:g}) s after the take-off")
            drawn = random.Random(a.seed).uniform(lo, hi)
            self.truth["fault_drawn_s_after_takeoff"] = round(drawn, 3)
            steps.append((self.after_takeoff_ms(drawn), "fault", a.fault))
        steps.append((self.after_takeoff_ms(a.duration), "end", ""))
        return sorted(steps)

    def fly(self) -> None:
        for t_ms, action, arg in self.plan():
            self.v.sleep_until(t_ms)
            if action == "mode":
                self.mode(arg)
                if arg == "GUIDED" and self.a.guided_probe_deg is not None:
                    self.truth["guided_probe"] = probe_attitude(self.v, self.a.guided_probe_deg)
            elif action == "fault":
                self.inject(arg)
            else:
                break
        if self.a.land:
            self.v.listeners.remove(self.on_ground_impact)
            self.truth.update(land(self.v, self.mode, self.log))
        self.truth["end_time_boot_ms"] = self.v.t_ms

    def inject(self, name: str) -> None:
        v = self.v
        kind, element, servo, writes, clears, hold = FAULTS[name]
        hold = self.a.fault_hold if self.a.fault_hold is not None else hold
        writes = [(p, self.a.gyro_bias if val is None else val) for p, val in writes]
        f = {"kind": kind, "element": element, "servo": servo, "params": dict(writes),
             "cleared_by": dict(clears), "rel_alt_m_before": v.rel_alt_m(),
             "param_echo_time_boot_ms": {}}
        if kind != "gyro_bias":  # the multiplier acts only under the mask: write it first
            v.set_param(*writes[0])
            writes = writes[1:]
        for i, (p, val) in enumerate(writes):
            sent, echo = v.set_param(p, val)
            f["param_echo_time_boot_ms"][p] = echo
            if i == 0:
                f["param_set_sent_time_boot_ms"] = sent
                f["onset_time_boot_ms"] = echo
        f["onset_uncertainty_ms"] = 25 + f["onset_time_boot_ms"] - f["param_set_sent_time_boot_ms"]
        f["onset_s_after_takeoff"] = round((f["onset_time_boot_ms"] - self.takeoff_ms) / 1000, 3)
        self.log(f"fault {name} on at {f['onset_time_boot_ms']} ms: {dict(writes)}")
        low = [v.rel_alt_m() or 0.0]
        track = lambda m: low.append(m.relative_alt / 1000) if m.get_type() == "GLOBAL_POSITION_INT" else None  # noqa: E731,E501
        v.listeners.append(track)
        v.sleep_until(f["onset_time_boot_ms"] + int(hold * 1000))
        for p, val in clears:
            _, echo = v.set_param(p, val)
            f.setdefault("cleared_time_boot_ms", echo)
        f["duration_ms"] = f["cleared_time_boot_ms"] - f["onset_time_boot_ms"]
        self.log(f"fault {name} cleared at {f['cleared_time_boot_ms']} ms")
        v.sleep_until(f["cleared_time_boot_ms"] + 15_000)
        v.listeners.remove(track)
        f["min_rel_alt_m_during_and_15s_after"] = round(min(low), 1)
        self.truth["faults"].append(f)
        if min(low) < 2.0:
            raise DriverError(f"ground contact after {name} (min rel alt {min(low):.1f} m)")


def probe_attitude(v: Vehicle, roll_deg: float, pitch_deg: float = 5.0,
                   hold_s: float = 8.0) -> dict:
    """SET_ATTITUDE_TARGET (attitude only: body rates and thrust ignored, type_mask 0b1000111)
    at 10 Hz for hold_s; returns the commanded angles and the ATTITUDE / NAV_CONTROLLER_OUTPUT
    means over the last 3 s (deg)."""
    from score import quat

    q = quat(math.radians(roll_deg), math.radians(pitch_deg), 0.0)
    end, nxt, seen = v.t_ms + int(hold_s * 1000), 0, []
    while v.t_ms < end:
        if v.t_ms >= nxt:
            v.m.mav.set_attitude_target_send(v.t_ms, v.m.target_system, 1, 0b1000111, q,
                                             0, 0, 0, 0.5)
            nxt = v.t_ms + 100
        v.pump()
        att, nav = v.last.get("ATTITUDE"), v.last.get("NAV_CONTROLLER_OUTPUT")
        if att is not None and nav is not None and v.t_ms > end - 3000:
            seen.append((math.degrees(att.roll), math.degrees(att.pitch), nav.nav_roll,
                         nav.nav_pitch))
    mean = lambda i: round(sum(x[i] for x in seen) / max(1, len(seen)), 2)  # noqa: E731
    return {"roll_cmd_deg": roll_deg, "pitch_cmd_deg": pitch_deg, "samples": len(seen),
            "roll_deg": mean(0), "pitch_deg": mean(1), "nav_roll_deg": mean(2),
            "nav_pitch_deg": mean(3)}


def ground_contacts(truth: dict) -> dict:
    """The simulator's "SIM Hit ground" lines after the take-off: before the landing mission
    they are unwanted contacts (`ground_contact_after_takeoff_time_boot_ms`), the first one
    after it is the touch-down (`touchdown_time_boot_ms`, None without a landing)."""
    hits = [x["time_boot_ms"] for x in truth.get("statustext", [])
            if x["text"].startswith("SIM Hit ground")
            and x["time_boot_ms"] > (truth.get("takeoff_time_boot_ms") or 0)]
    land_ms = truth.get("landing_started_time_boot_ms")
    return {"ground_contact_after_takeoff_time_boot_ms":
            [t for t in hits if land_ms is None or t < land_ms],
            "touchdown_time_boot_ms": next((t for t in hits if land_ms and t >= land_ms), None)}


def main(argv=None) -> int:
    a = parse_args(argv)
    v = Vehicle(a.connect, a.tlog, a.speed_factor)
    flight = Flight(v, a)
    status = 0
    try:
        flight.setup()
        flight.arm_and_take_off()
        flight.fly()
    except DriverError as e:
        flight.log(f"error: {e}")
        flight.truth["error"] = str(e)
        flight.truth.setdefault("end_time_boot_ms", v.t_ms)
        status = 1
    flight.truth["statustext"] = [{"time_boot_ms": t, "text": s} for t, s in v.texts]
    flight.truth.update(ground_contacts(flight.truth))
    with open(a.truth, "w") as fh:
        json.dump(flight.truth, fh, indent=1)
    v.close()
    return status


if __name__ == "__main__":
    sys.exit(main())
