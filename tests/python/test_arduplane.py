"""The companion beside ArduPilot's real ArduPlane SITL (issue 11): live flights, scored.

Each flight is `tests/arduplane/run_flight.py` (SITL in a private network namespace, the
driver on 5760, `mavftc run --mode monitor|attitude` on 5762, default companion settings plus
at most the airframe file `$MAVFTC_ARDUPLANE_AIRFRAME`). Flights are flown once per session,
lazily, and shared by the tests that judge them; their folders are kept under pytest's tmp.

Markers: every test here is `arduplane` (they need root for `unshare --net` and the shared
tools: skipped with the reason otherwise); the issue's acceptance criteria are also
`arduplane_criteria` (`pytest -m "arduplane and not arduplane_criteria"` checks the driver,
truth and scoring alone). Environment: `MAVFTC_SHARED` (default `<repo>/../shared`),
`MAVFTC_BIN`, `MAVFTC_ARDUPLANE_SPEEDUP` (default 8), `MAVFTC_ARDUPLANE_AIRFRAME` (default
`airframes/arduplane-plane.identified.toml`; empty: none),
`MAVFTC_ARDUPLANE_KEEP_BIN` (keep the SITL's DataFlash logs, ~20 MB a flight).
The figures table (false alarms, detection delay, blame, attitude change, stream rate) is
printed at the end of the module and written to `arduplane_figures.txt` in the session tmp.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import sitl_flights
import support

AP_DIR = support.REPO / "tests" / "arduplane"
sys.path.insert(0, str(AP_DIR))
# By path, under its own name: both live-autopilot modules have a score.py, and a plain
# `import score` in one pytest session would give the second module the first one's.
score = sitl_flights.load_module("arduplane_score", AP_DIR / "score.py")

SHARED = Path(os.environ.get("MAVFTC_SHARED", support.REPO.parent / "shared"))
WITH_AP = SHARED / "tools" / "arduplane" / "with-arduplane.sh"
SPEEDUP = os.environ.get("MAVFTC_ARDUPLANE_SPEEDUP", "8")
# The airframe of this aircraft that `mavftc identify` produced from the shared nominal_calm and
# nominal_wind logs (README "ArduPlane"); MAVFTC_ARDUPLANE_AIRFRAME="" flies the companion's
# built-in default.
AIRFRAME = os.environ.get("MAVFTC_ARDUPLANE_AIRFRAME",
                          str(support.REPO / "airframes" / "arduplane-plane.identified.toml"))

# Acceptance criteria (issue 11, "Must show").
HARDOVER_DELAY_MS = 250
HARDOVER_ATTITUDE_DEG = 10.0
GYRO_DELAY_MS = 2000
NOMINAL_MIN_S = 180.0


_SKIP = sitl_flights.why_skip(WITH_AP)
pytestmark = [pytest.mark.arduplane, pytest.mark.skipif(_SKIP is not None, reason=_SKIP or "")]

# name -> (run_flight options, driver options). Seeds fixed; onsets drawn within the window.
PLAN = ["--fault-window", "45,75"]
FLIGHTS = {
    "nominal_calm": ([], ["--duration", "190", "--cruise-at", "90", "--rtl-at", "150",
                          "--land", "--seed", "11"]),
    "nominal_wind": ([], ["--duration", "190", "--wind", "6,200,2", "--rtl-at", "150",
                          "--land", "--seed", "12"]),
    "nominal_breeze": ([], ["--duration", "190", "--wind", "3,90,0.5", "--cruise-at", "120",
                            "--land", "--seed", "13"]),
    "aileron_hardover": ([], ["--fault", "aileron_hardover", *PLAN, "--duration", "100",
                              "--seed", "21"]),
    "elevator_hardover": ([], ["--fault", "elevator_hardover", *PLAN, "--duration", "100",
                               "--wind", "4,180,0", "--seed", "22"]),
    "rudder_hardover": ([], ["--fault", "rudder_hardover", *PLAN, "--duration", "100",
                             "--seed", "23"]),
    "gyro_bias_x": ([], ["--fault", "gyro_bias_x", "--gyro-bias", "0.1", *PLAN,
                         "--duration", "110", "--seed", "24"]),
    "guided_attitude": (["--mode", "attitude"], ["--guided-at", "40", "--duration", "80",
                                                 "--seed", "31"]),
}
NOMINAL = ["nominal_calm", "nominal_wind", "nominal_breeze"]
HARDOVERS = {"aileron_hardover": "aileron", "elevator_hardover": "elevator",
             "rudder_hardover": "rudder"}


def _drop_bin(out: Path) -> None:
    if not os.environ.get("MAVFTC_ARDUPLANE_KEEP_BIN"):  # ~20 MB of DataFlash per flight
        for b in (out / "sitl" / "logs").glob("*.BIN"):
            b.unlink()


_load = sitl_flights.load_json


@pytest.fixture(scope="module")
def flights(tmp_path_factory, mavftc_bin, request):
    base = ["--speedup", SPEEDUP] + (["--airframe", AIRFRAME] if AIRFRAME else [])
    f = sitl_flights.Flights(tmp_path_factory.mktemp("arduplane"), AP_DIR / "run_flight.py",
                             base, FLIGHTS, {"MAVFTC_BIN": str(mavftc_bin),
                                             "MAVFTC_SHARED": str(SHARED)}, after=_drop_bin)
    yield f
    lines = [score.HEADER] + [score.row(n, d["score"]) for n, d in f.done.items()]
    lines.append(f"total wall time {sum(d['wall_s'] for d in f.done.values()):.0f} s "
                 f"for {len(f.done)} flights at --speedup {SPEEDUP}")
    sitl_flights.figures(lines, request, f.root / "arduplane_figures.txt")


flown = sitl_flights.flown


# --- the driver, truth and scoring (no judgement of the companion) -----------------------
@pytest.mark.parametrize("name", NOMINAL)
def test_nominal_flight_boot_to_landing(flights, name):
    d = flown(flights, name)
    t = d["truth"]
    assert t["armed_time_boot_ms"] > 0 and t["takeoff_time_boot_ms"] > 0
    assert t["landed_time_boot_ms"] - t["takeoff_time_boot_ms"] >= NOMINAL_MIN_S * 1000
    assert t["disarmed_time_boot_ms"] >= t["landed_time_boot_ms"]
    assert t["touchdown_time_boot_ms"] is not None, "no touch-down seen"
    assert t["ground_contact_after_takeoff_time_boot_ms"] == [], "ground contact before landing"
    assert t["faults"] == []


@pytest.mark.parametrize("name", [*HARDOVERS, "gyro_bias_x"])
def test_fault_flight_truth(flights, name):
    d = flown(flights, name)
    (f,) = d["truth"]["faults"]
    lo, hi = (float(x) for x in PLAN[1].split(","))
    assert lo - 1 <= f["onset_s_after_takeoff"] <= hi + 1
    assert f["param_set_sent_time_boot_ms"] <= f["onset_time_boot_ms"] < f["cleared_time_boot_ms"]
    assert f["min_rel_alt_m_during_and_15s_after"] > 10, "the aircraft must recover"
    assert d["truth"]["ground_contact_after_takeoff_time_boot_ms"] == []


def test_arduplane_obeys_attitude_in_guided(tmp_path, mavftc_bin):
    """ArduPlane flies SET_ATTITUDE_TARGET in GUIDED (the driver commands, no companion)."""
    out = tmp_path / "probe"
    r = subprocess.run([sys.executable, str(AP_DIR / "run_flight.py"), "--out", str(out),
                        "--speedup", SPEEDUP, "--no-companion", "--", "--duration", "60",
                        "--guided-at", "40", "--guided-probe-deg", "25", "--seed", "5"],
                       env=dict(os.environ, MAVFTC_SHARED=str(SHARED)), capture_output=True,
                       text=True, timeout=600)
    p = _load(out / "truth.json").get("guided_probe")
    assert p, f"no probe result: {r.stderr[-2000:]}"
    assert abs(p["nav_roll_deg"] - 25) < 2 and abs(p["roll_deg"] - 25) < 5, p


# --- the criteria on the companion ------------------------------------------------
@pytest.mark.arduplane_criteria
@pytest.mark.parametrize("name", NOMINAL)
def test_no_false_alarm_boot_to_landing(flights, name):
    s = flown(flights, name)["score"]
    assert s["false_alarms"] == [], f"{name}: declarations with no fault: {s['false_alarms']}"


@pytest.mark.arduplane_criteria
@pytest.mark.parametrize("name", list(HARDOVERS))
def test_hardover_detected_fast_and_blamed(flights, name):
    s = flown(flights, name)["score"]
    (f,) = s["faults"]
    assert s["false_alarms"] == [], s["false_alarms"]
    assert f["detected"], f"{name}: not detected ({f})"
    assert f["detect_delay_ms"] <= HARDOVER_DELAY_MS, f
    assert f["attitude_change_deg"] < HARDOVER_ATTITUDE_DEG, f
    assert f["blame_ok"], f"{name}: blamed {f['blamed']!r}, not the {HARDOVERS[name]}"


@pytest.mark.arduplane_criteria
def test_gyro_bias_detected_on_its_axis(flights):
    s = flown(flights, "gyro_bias_x")["score"]
    (f,) = s["faults"]
    assert s["false_alarms"] == [], s["false_alarms"]
    assert f["detected"] and f["detect_delay_ms"] <= GYRO_DELAY_MS, f
    assert f["blame_ok"], f"blamed {f.get('blamed')!r}, not the x (roll) gyro"


@pytest.mark.arduplane_criteria
def test_stream_backoff_live(flights):
    """At SCHED_LOOP_RATE 50 the companion's requests above 40 Hz are refused: it must back
    off and run on what is granted (about 40 Hz of gyro samples)."""
    s = flown(flights, "nominal_calm")["score"]["stream"]
    assert s["interval_acks_accepted"] and s["interval_acks_accepted"] > 0, s
    assert 30.0 <= s["gyro_rate_hz"] <= 45.0, s


@pytest.mark.arduplane_criteria
def test_attitude_mode_in_guided(flights):
    """`--mode attitude` beside ArduPlane in GUIDED: setpoints go out, the aircraft flies on,
    and nothing is declared without a fault."""
    d = flown(flights, "guided_attitude")
    s = d["score"]
    assert any(m["mode"] == "GUIDED" and m["ack"] == 0 for m in d["truth"]["mode_changes"])
    assert s["setpoints_sent"] and s["setpoints_sent"] > 0, s
    assert s["false_alarms"] == [], s["false_alarms"]
    assert d["truth"]["ground_contact_after_takeoff_time_boot_ms"] == []


@pytest.mark.arduplane_criteria
@pytest.mark.parametrize("name", list(FLIGHTS))
def test_replay_of_the_companion_tlog_gives_the_live_transitions(flights, mavftc_bin, name):
    """`mavftc replay` of the tlog the companion wrote (`--tlog`) reproduces the live run's
    supervisor transitions exactly: same states, same samples, same words."""
    d = flown(flights, name)
    out = Path(d["out"])
    live = _load(out / "companion.json")["transitions"]
    cmd = [str(mavftc_bin), "replay", str(out / "companion.tlog"), "--json"]
    cmd += ["--airframe", AIRFRAME] if AIRFRAME else []
    cmd += FLIGHTS[name][0]  # the companion's --mode
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads(r.stdout)["transitions"]
    key = lambda ts: [(t["from"], t["to"], round(t["sample_t_s"], 6), t["text"]) for t in ts]
    assert key(rep) == key(live), f"{name}: replay {key(rep)} vs live {key(live)}"
