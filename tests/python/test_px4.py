"""The companion beside PX4 v1.16.0 SITL (SIH fixed-wing airframe 10041, issue 15): live
flights, scored.

Each flight is `tests/px4/run_flight.py` (PX4 in a private network namespace, the driver on
PX4's GCS link, `mavftc run` on the onboard link `udpin:127.0.0.1:14540`, default companion
settings plus at most the airframe file `$MAVFTC_PX4_AIRFRAME`). Flights are flown once per
session, lazily, and shared by the tests that judge them; their folders are kept under
pytest's tmp.

Markers: every test here is `px4` (they need root for `unshare --net` and the shared tools:
skipped with the reason otherwise); the issue's acceptance criteria are also `px4_criteria`.
Environment: `MAVFTC_SHARED` (default `<repo>/../shared`), `MAVFTC_BIN`, `MAVFTC_PX4_SPEED`
(PX4_SIM_SPEED_FACTOR, default 5), `MAVFTC_PX4_AIRFRAME`.
The figures table is printed at the end of the module and written to `px4_figures.txt` in the
session tmp.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import sitl_flights
import support

PX4_DIR = support.REPO / "tests" / "px4"
sys.path.insert(0, str(PX4_DIR))
# By path, under its own name: both live-autopilot modules have a score.py, and a plain
# `import score` in one pytest session would give the second module the first one's.
score = sitl_flights.load_module("px4_score", PX4_DIR / "score.py")

SHARED = Path(os.environ.get("MAVFTC_SHARED", support.REPO.parent / "shared"))
WITH_PX4 = SHARED / "tools" / "px4" / "with-px4.sh"
SPEED = os.environ.get("MAVFTC_PX4_SPEED", "5")
# The airframe given to the companion (written from PX4's SIH parameters; see its header).
AIRFRAME = os.environ.get("MAVFTC_PX4_AIRFRAME",
                          str(support.REPO / "airframes" / "px4-sih-plane.toml"))

NOMINAL_MIN_S = 180.0  # issue 15: nominal flights of at least 3 minutes
STREAM_MIN_HZ = 200.0  # PX4 grants 250 Hz requests; SIH delivers ~230-245 Hz


_SKIP = sitl_flights.why_skip(WITH_PX4)
pytestmark = [pytest.mark.px4, pytest.mark.skipif(_SKIP is not None, reason=_SKIP or "")]

# name -> (run_flight options, driver options). Seeds fixed; the thrust-loss onset is drawn.
OFFBOARD_RUN = ["--mode", "rates", "--set", "companion.engage=true",
                "--set", "companion.engage_delay_s=30"]
FLIGHTS = {
    "nominal_1": (["--keep-ulog"], ["--duration", "150", "--seed", "41", "--land"]),
    "nominal_2": ([], ["--duration", "170", "--seed", "42", "--land"]),
    "nominal_3": ([], ["--duration", "190", "--seed", "43", "--land"]),
    "thrust_loss": ([], ["--duration", "120", "--thrust-loss-window", "40,60", "--seed", "44",
                         "--land"]),
    # rates mode: the companion streams setpoints, asks for OFFBOARD 30 s after its gate opened
    # (in the loiter), flies a hold for 20 s, is frozen (SIGSTOP) for 8 s: PX4's failsafe.
    "offboard": (OFFBOARD_RUN, ["--duration", "100", "--offboard-wait", "60",
                                "--freeze-companion-after", "20", "--freeze-s", "8",
                                "--seed", "45", "--land"]),
    # the same in attitude mode (attitude quaternion + held throttle in OFFBOARD).
    "offboard_attitude": (["--mode", "attitude"] + OFFBOARD_RUN[2:],
                          ["--duration", "100", "--offboard-wait", "60",
                           "--freeze-companion-after", "20", "--freeze-s", "8",
                           "--seed", "46", "--land"]),
}
# PX4: COM_OF_LOSS_T 1 s, then COM_FAIL_ACT_T 5 s of hold before the failsafe action.
OFFBOARD_EXIT_MAX_S = 8.0
OFFBOARD_TRACK_MAX_RAD_S = 0.15
NOMINAL = ["nominal_1", "nominal_2", "nominal_3"]


@pytest.fixture(scope="module")
def flights(tmp_path_factory, mavftc_bin, request):
    base = ["--speed", SPEED] + (["--airframe", AIRFRAME] if AIRFRAME else [])
    f = sitl_flights.Flights(tmp_path_factory.mktemp("px4"), PX4_DIR / "run_flight.py", base,
                             FLIGHTS, {"MAVFTC_BIN": str(mavftc_bin),
                                       "MAVFTC_SHARED": str(SHARED)})
    yield f
    lines = [score.HEADER] + [score.row(n, d["score"]) for n, d in f.done.items()]
    lines.append(f"total wall time {sum(d['wall_s'] for d in f.done.values()):.0f} s "
                 f"for {len(f.done)} flights at PX4_SIM_SPEED_FACTOR {SPEED}")
    for n, d in f.done.items():  # the companion's own summary of each flight
        err = d["out"] / "companion.err"
        if err.exists():
            text = err.read_text(errors="replace")
            i = text.find("mavftc run summary:")
            if i >= 0:
                lines.append(f"--- {n}: companion summary")
                lines += text[i:].splitlines()[:14]
    sitl_flights.figures(lines, request, f.root / "px4_figures.txt")


flown = sitl_flights.flown


def companion_err(d: dict) -> str:
    return (d["out"] / "companion.err").read_text(errors="replace")


# --- the driver, streams and channel map (no judgement of the detector) ------------------
@pytest.mark.parametrize("name", NOMINAL)
def test_nominal_flight_boot_to_landing(flights, name):
    d = flown(flights, name)
    t, s = d["truth"], d["score"]
    assert t["armed_ms"] > 0 and t["takeoff_ms"] > t["armed_ms"]
    assert s["landed"], "PX4 did not disarm after landing"
    assert s["flight_s"] >= NOMINAL_MIN_S, s["flight_s"]
    assert any(m == "AUTO.LOITER" for _, m in t["modes"]) and "rtl_ms" in t


@pytest.mark.parametrize("name", NOMINAL)
def test_streams_granted_at_full_rate(flights, name):
    s = flown(flights, name)["score"]["stream"]
    assert s["interval_acks_accepted"] and s["interval_acks_accepted"] >= 3, s
    assert s["gyro_rate_hz"] >= STREAM_MIN_HZ, s
    assert s["gap_resets"] == 0 and s["telemetry_losses"] == 0, s


@pytest.mark.parametrize("name", NOMINAL)
def test_mode_changes_known_from_current_mode(flights, name):
    """PX4 grants CURRENT_MODE and sends it at a mode change: the RTL is shown by it no later
    than by the 1 Hz HEARTBEAT (the flight-phase gate's mode settle starts from the first)."""
    mc = flown(flights, name)["score"]["mode_changes"]
    rtl = [c for c in mc["changes"] if c["mode"] == hex(0x0504_0000)]
    assert rtl and rtl[0]["current_mode_ms"] is not None, mc
    assert rtl[0]["current_mode_ms"] <= rtl[0]["heartbeat_ms"], mc
    assert mc["mode_lead_s"] is not None and mc["mode_lead_s"] >= 0, mc


def test_channel_map_read_from_px4_at_connect(flights):
    """PWM_MAIN_FUNCn (integers bit-for-bit in the float) → servo k → CA_SV_CS{k-1}_TYPE: the
    map comes from the autopilot and is reported (SIH has no PWM_MAIN_MIN/MAX: said)."""
    # The summary's STATUSTEXT pieces, re-joined: "[  1.581 s] " prefixes and line ends off.
    err = re.sub(r"\s*\[\s*[\d.]+ s\]\s*", " ", companion_err(flown(flights, "nominal_1")))
    err = " ".join(err.split())
    assert "(from autopilot" in err and "channel map refused" not in err, err[-3000:]
    assert re.search(r"aileron\S*=1\b", err) and re.search(r"elevator\S*=2\b", err), err[-3000:]
    assert "rudder=3" in err and "PX4's default 1000..2000" in err, err[-3000:]


def test_thrust_loss_flight_truth(flights):
    d = flown(flights, "thrust_loss")
    (f,) = d["truth"]["faults"]
    assert f["kind"] == "thrust_loss" and 40 <= f["drawn_s_after_takeoff"] <= 60
    assert f["sent_ms"] <= f["onset_ms"]


# --- the criteria on the companion ------------------------------------------------
@pytest.mark.px4_criteria
@pytest.mark.parametrize("name", NOMINAL)
def test_no_false_alarm_boot_to_landing(flights, name):
    s = flown(flights, name)["score"]
    assert s["false_alarms"] == [], f"{name}: declarations with no fault: {s['false_alarms']}"


@pytest.mark.px4_criteria
def test_thrust_loss_not_blamed_on_a_surface_or_gyro(flights):
    s = flown(flights, "thrust_loss")["score"]
    assert s["false_alarms"] == [], s["false_alarms"]
    assert not s["fault_blamed_on_element"], s["after_fault"]


@pytest.mark.px4_criteria
def test_offboard_rates_followed_and_failsafe_on_loss(flights):
    """`--mode rates` with companion.engage: PX4 enters OFFBOARD on the companion's request,
    follows its hold reference, and when the companion stops (frozen) its offboard-loss
    failsafe takes over; the companion reports the departure."""
    d = flown(flights, "offboard")
    s, t = d["score"], d["truth"]
    o = s["offboard"]
    assert o["asked_for_offboard"] and "offboard_ms" in t, o
    assert o["tracking_rmse_all_rad_s"] < OFFBOARD_TRACK_MAX_RAD_S, o
    assert o["last_setpoint_to_exit_s"] is not None, o
    assert 0 < o["last_setpoint_to_exit_s"] <= OFFBOARD_EXIT_MAX_S, o
    assert o["failsafe_mode"] != "OFFBOARD" and o["reported_exit"], o
    assert s["landed"], "the aircraft must come back and land"


@pytest.mark.px4_criteria
def test_offboard_flight_boot_to_offboard_without_false_alarm(flights):
    """No declaration from boot through the OFFBOARD segment, the failsafe and the return to
    OFFBOARD after the thaw (the flight's RTL handback is judged by the next test)."""
    d = flown(flights, "offboard")
    rtl = d["truth"]["rtl_ms"]
    early = [x for x in d["score"]["false_alarms"] if x["t_ms"] < rtl - 1000]
    assert early == [], early


@pytest.mark.px4_criteria
def test_offboard_handback_to_px4_without_false_alarm(flights):
    """PX4 takes back control for RTL up to 1 s before its 1 Hz HEARTBEAT shows it; the
    companion sees it from CURRENT_MODE (and from PX4's ATTITUDE_TARGET coming back, absent in
    OFFBOARD rate control) and holds judgement through the handback's transient."""
    s = flown(flights, "offboard")["score"]
    assert s["false_alarms"] == [], s["false_alarms"]


@pytest.mark.px4_criteria
def test_offboard_attitude_mode_and_failsafe_on_loss_without_false_alarm(flights):
    """`--mode attitude`: PX4 enters OFFBOARD on the companion's request and flies its attitude
    setpoints; frozen, the companion is replaced by PX4's failsafe (reported); no declaration
    boot to landing (in attitude offboard ATTITUDE_TARGET keeps streaming: only the mode,
    from CURRENT_MODE, shows the handback)."""
    d = flown(flights, "offboard_attitude")
    s, t = d["score"], d["truth"]
    o = s["offboard"]
    assert o["asked_for_offboard"] and "offboard_ms" in t, o
    assert o["last_setpoint_to_exit_s"] is not None, o
    assert 0 < o["last_setpoint_to_exit_s"] <= OFFBOARD_EXIT_MAX_S, o
    assert o["failsafe_mode"] != "OFFBOARD" and o["reported_exit"], o
    assert s["landed"], "the aircraft must come back and land"
    assert s["false_alarms"] == [], s["false_alarms"]


def _identify(mavftc_bin, log: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(mavftc_bin), "identify", str(log), "--airframe",
                           str(support.REPO / "airframes" / "px4-sih-plane.toml"),
                           "--out", str(out)], capture_output=True, text=True, timeout=600)


def test_identify_reads_the_flights_ulog(flights, mavftc_bin):
    """`mavftc identify` on the ULog PX4 wrote during nominal_1: it reads it (the figures are
    printed; a refusal must name the axis and the manoeuvre)."""
    d = flown(flights, "nominal_1")
    (ulog,) = sorted(d["out"].glob("px4/rootfs/log/*/*.ulg"))
    r = _identify(mavftc_bin, ulog, d["out"] / "identified.toml")
    (d["out"] / "identify.txt").write_text(r.stdout + r.stderr)
    _say(f"identify {ulog.name}:\n{r.stdout}{r.stderr}")
    assert "gyro samples" in r.stdout + r.stderr, r.stderr[-2000:]
    if r.returncode != 0:
        assert "not enough excitation" in r.stderr and "fly" in r.stderr, r.stderr[-2000:]
        pytest.skip(f"identify refused the nominal flight: {r.stderr.strip()[-300:]}")
    assert "rms_hold" in r.stdout


@pytest.mark.px4_criteria
def test_replay_of_the_flight_with_its_identified_model(flights, mavftc_bin):
    """`mavftc replay` of nominal_1's companion tlog with the model identified from its ULog:
    no fault declared."""
    d = flown(flights, "nominal_1")
    af = d["out"] / "identified.toml"
    if not af.exists():
        pytest.skip("no identified model (see test_identify_reads_the_flights_ulog)")
    r = subprocess.run([str(mavftc_bin), "replay", str(d["out"] / "companion.tlog"),
                        "--airframe", str(af), "--json"], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads(r.stdout)
    n = rep["counters"]["faults_declared"]
    _say(f"replay nominal_1 with its identified model: faults declared {n}")
    assert n == 0, rep["detections"]


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)
