"""Real MAVLink clients against `mavftc sitl` while `mavftc run` (the companion) is
connected to the same SITL port: pymavlink as a GCS, MAVProxy headless (tlog read back
with mavlogdump) and MAVSDK (the native 4.x binding).

The SITL listens (udpin) and sends to every peer it has heard from, forwarding each
peer's datagrams to the others, so a GCS on the SITL's port also sees the companion's
FTC_* messages (system 1, component 191).
"""

import asyncio
import json
import math
import os
import re
import subprocess
import sys
import time

import pytest

import support
from support import Collector, connect

GCS_SYS = 255
GCS_COMP = 190  # MAV_COMP_ID_MISSIONPLANNER
SITL_MARKER = 0x46540000
RUDDER = 4  # surface slot of the seed-000 airframe's rudder (servo channel 5)


def start_sitl(procs, mavftc_bin, port, tmp_path, *extra, duration=120):
    return procs.start(
        "sitl",
        [
            mavftc_bin, "sitl", "--listen", f"udpin:127.0.0.1:{port}", "--seed", 7,
            "--duration", duration, "--summary-json", tmp_path / "sitl.json", *extra,
        ],
    )


def start_companion(procs, mavftc_bin, port, tmp_path, duration=60):
    return procs.start(
        "companion",
        [
            mavftc_bin, "run", "--connect", f"udpout:127.0.0.1:{port}",
            "--duration", duration, "--summary-json", tmp_path / "companion.json",
        ],
    )


class Gcs:
    """pymavlink as a ground station (udpout to the SITL)."""

    def __init__(self, port):
        self.conn = connect(f"udpout:127.0.0.1:{port}", "mavftc", GCS_SYS, GCS_COMP)
        self.mav = self.conn.mav
        self.col = Collector(self.conn)
        self.next_hb = 0.0

    def tick(self):
        if time.monotonic() >= self.next_hb:
            self.mav.heartbeat_send(6, 8, 0, 0, 4)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID
            self.next_hb = time.monotonic() + 0.5

    def wait(self, pred, timeout, what, since=None):
        return self.col.wait_for(pred, timeout, what, tick=self.tick, since=since)

    def pump(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.tick()
            self.col.drain(0.05)

    def command(self, cmd, params, timeout=3.0):
        """COMMAND_LONG to the SITL (1, 1); returns its COMMAND_ACK."""
        start = len(self.col.msgs)
        self.mav.command_long_send(1, 1, cmd, 0, *params)
        ack = self.wait(
            lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd and m.get_srcComponent() == 1,
            timeout,
            f"COMMAND_ACK for {cmd}",
        )
        return ack, start

    def texts_since(self, start, comp):
        return [
            m.text
            for m in self.col.msgs[start:]
            if m.get_type() == "STATUSTEXT" and m.get_srcComponent() == comp
        ]

    def close(self):
        self.conn.close()


def is_from(m, type_name, comp):
    return m.get_type() == type_name and m.get_srcSystem() == 1 and m.get_srcComponent() == comp


def test_pymavlink_gcs_injects_faults_beside_the_companion(mavftc_mod, free_port, procs, mavftc_bin, tmp_path):
    port = free_port()
    sitl = start_sitl(procs, mavftc_bin, port, tmp_path)
    gcs = Gcs(port)
    try:
        hb = gcs.wait(lambda m: is_from(m, "HEARTBEAT", 1), 10, "SITL HEARTBEAT")
        assert hb.type == mavftc_mod.MAV_TYPE_FIXED_WING
        assert hb.autopilot == mavftc_mod.MAV_AUTOPILOT_GENERIC
        assert hb.custom_mode & 0xFFFF0000 == SITL_MARKER and hb.custom_mode & 0xFFFF == 0

        comp = start_companion(procs, mavftc_bin, port, tmp_path)
        found = gcs.wait(
            lambda m: is_from(m, "STATUSTEXT", support.COMPANION_COMP) and "found" in m.text,
            10,
            "companion STATUSTEXT (forwarded by the SITL)",
        )
        assert "found mavftc SITL (sys 1 comp 1)" in found.text, found.text
        gcs.wait(lambda m: is_from(m, "FTC_STATUS", support.COMPANION_COMP), 5, "forwarded FTC_STATUS")
        chb = gcs.wait(lambda m: is_from(m, "HEARTBEAT", support.COMPANION_COMP), 3, "companion HEARTBEAT")
        assert chb.type == support.MAV_TYPE_ONBOARD_CONTROLLER
        assert chb.autopilot == support.MAV_AUTOPILOT_INVALID
        gcs.pump(1.0)
        truth = gcs.col.of("FTC_FAULT_TRUTH", 1)
        assert truth and all(m.fault_count == 0 for m in truth), "faults before any injection"

        # MAV_CMD_INJECT_FAILURE: servo (102), stuck (2), instance 5 (the rudder).
        ack, start = gcs.command(support.MAV_CMD_INJECT_FAILURE, [102, 2, 5, 0, 0, 0, 0])
        assert ack.result == support.MAV_RESULT_ACCEPTED, ack
        txt = gcs.wait(
            lambda m: is_from(m, "STATUSTEXT", 1) and m.text.startswith("SITL t=") and " fault: " in m.text,
            3,
            "SITL STATUSTEXT for the fault",
            since=start,
        )
        assert "rudder stuck" in txt.text, txt.text
        t = gcs.wait(
            lambda m: is_from(m, "FTC_FAULT_TRUTH", 1) and m.fault_count >= 1, 2, "FTC_FAULT_TRUTH with the fault",
            since=start,
        )
        assert t.fault_count == 1
        assert (t.unit[0], t.index[0], t.kind[0], t.profile[0]) == (0, RUDDER, 1, 0), t
        assert 0 < t.onset_s[0] <= t.time_usec * 1e-6 + 1e-3, t
        onset_us = t.onset_s[0] * 1e6
        # The companion keeps reporting on samples after the onset.
        after = gcs.wait(
            lambda m: is_from(m, "FTC_STATUS", support.COMPANION_COMP) and m.time_usec > onset_us + 500_000,
            4,
            "FTC_STATUS after the fault",
        )
        assert 0 <= after.state <= 4 and after.output_mode == 0

        # Refused commands: DENIED + a STATUSTEXT, nothing injected, SITL still streaming.
        bad = {
            "eta 1.5": (support.MAV_CMD_FTC_INJECT_FAULT, [0, 2, 4, 1.5, 0, 0, 0]),
            "surface 9": (support.MAV_CMD_FTC_INJECT_FAULT, [0, 9, 1, 0.1, 0, 0, 0]),
            "NaN magnitude": (support.MAV_CMD_FTC_INJECT_FAULT, [1, 0, 5, float("nan"), 0, 0, 0]),
            "servo instance 9": (support.MAV_CMD_INJECT_FAILURE, [102, 2, 9, 0, 0, 0, 0]),
        }
        for what, (cmd, params) in bad.items():
            ack, start = gcs.command(cmd, params)
            assert ack.result == support.MAV_RESULT_DENIED, (what, ack)
            gcs.wait(
                lambda m: is_from(m, "STATUSTEXT", 1) and "refused" in m.text,
                2,
                f"SITL STATUSTEXT refusing {what}",
                since=start,
            )
        last_imu = gcs.col.of("HIGHRES_IMU", 1)[-1].time_usec
        gcs.wait(
            lambda m: is_from(m, "HIGHRES_IMU", 1) and m.time_usec > last_imu + 200_000,
            2,
            "HIGHRES_IMU after the refused commands",
        )
        t = gcs.wait(lambda m: is_from(m, "FTC_FAULT_TRUTH", 1), 1, "FTC_FAULT_TRUTH")
        assert t.fault_count == 1, "a refused command changed the injected faults"
        assert sitl.poll() is None and comp.poll() is None

        ack, start = gcs.command(support.MAV_CMD_FTC_CLEAR_FAULTS, [0] * 7)
        assert ack.result == support.MAV_RESULT_ACCEPTED
        gcs.wait(lambda m: is_from(m, "FTC_FAULT_TRUTH", 1) and m.fault_count == 0, 2, "cleared truth")

        # The forwarded FTC_STATUS are for SITL samples the GCS saw too.
        imu_times = {m.time_usec for m in gcs.col.of("HIGHRES_IMU", 1)}
        st = gcs.col.of("FTC_STATUS", support.COMPANION_COMP)
        assert len(st) >= 10, len(st)
        on_seen = sum(m.time_usec in imu_times for m in st)
        assert on_seen >= 0.9 * len(st), (on_seen, len(st))
    finally:
        gcs.close()

    assert procs.stop(comp) == 0, comp.tail()
    assert procs.stop(sitl) == 0, sitl.tail()
    cs = support.read_json(tmp_path / "companion.json")
    assert cs["autopilot"] == "MavftcSitl sys 1 comp 1", cs["autopilot"]
    # The SITL streams 6 of the 12 messages asked for (HIGHRES_IMU, ATTITUDE, SERVO_OUTPUT_RAW,
    # ATTITUDE_TARGET, VFR_HUD, EKF_STATUS_REPORT) and refuses the other 6 (CURRENT_MODE among
    # them).
    assert cs["counters"]["interval_acks_accepted"] == 6, cs["counters"]
    assert cs["counters"]["interval_acks_refused"] == 6, cs["counters"]
    assert cs["frames"]["crc_errors"] == 0 and cs["counters"]["rejected_values"] == 0, cs
    # Counted from the SITL's first (1 Hz) HEARTBEAT on.
    assert cs["counters"]["gyro_samples"] > 250, cs["counters"]
    ss = support.read_json(tmp_path / "sitl.json")
    assert ss["frames"]["crc_errors"] == 0 and ss["frames"]["unknown_ids"] == 0, ss
    assert ss["messages_in"] > 0


FAULT_SCENARIO = """
sigma_rad_s2 = 0.1
gyro_noise_std_rad_s = 0.002
reference_scale = 0.3

[[fault]]
unit = "surface"
index = 2
onset_s = 4.0
fault = { kind = "stuck", angle_rad = 0.15 }
"""


def mavlogdump(dialect_dir, tlog, *args, dialect=True):
    """Run pymavlink's mavlogdump.py on a tlog: with our dialect (through the
    with_dialect.py launcher) or stock (pymavlink's default dialect)."""
    argv = [sys.executable]
    if dialect:
        argv += [str(support.WITH_DIALECT), str(dialect_dir)]
    argv += [str(support.script("mavlogdump.py")), *args]
    if dialect:
        argv += ["--dialect", "mavftc"]
    argv.append(str(tlog))
    r = subprocess.run(
        argv, capture_output=True, text=True, timeout=90, env={**os.environ, "MAVLINK20": "1"}
    )
    assert r.returncode == 0, f"mavlogdump failed ({r.returncode}): {r.stderr[-2000:]}"
    return r.stdout


def test_mavproxy_headless_tlog_has_our_messages(dialect_dir, free_port, procs, mavftc_bin, tmp_path):
    mavproxy = support.script("mavproxy.py")
    if not mavproxy.exists():
        pytest.fail(f"{mavproxy} missing: run scripts/setup-python.sh")
    port = free_port()
    scen = tmp_path / "stuck.toml"
    scen.write_text(FAULT_SCENARIO)
    state = tmp_path / "mavproxy"
    state.mkdir()
    tlog = state / "flight.tlog"
    # MAVProxy first (its start-up is the slow part), then the SITL and the companion, so
    # that the log covers the SITL from its first second on.
    mp = procs.start(
        "mavproxy",
        [
            sys.executable, support.WITH_DIALECT, dialect_dir, mavproxy,
            f"--master=udpout:127.0.0.1:{port}", "--dialect=mavftc",
            "--daemon", "--non-interactive",
            f"--state-basedir={state}", f"--logfile={tlog}",
        ],
        cwd=state,
    )

    def wait_log(text, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            assert mp.poll() is None, f"MAVProxy exited early:\n{mp.tail()}"
            if text in mp.log():
                return
            time.sleep(0.1)
        pytest.fail(f"MAVProxy log has no {text!r} after {timeout} s:\n{mp.tail()}")

    wait_log("Waiting for heartbeat", 40)
    sitl = start_sitl(procs, mavftc_bin, port, tmp_path, "--scenario", scen)
    t_sitl = time.monotonic()
    comp = start_companion(procs, mavftc_bin, port, tmp_path)
    wait_log("Detected vehicle 1:1", 15)
    # Log until ~6.5 s of (real-time) simulation: past the fault onset at t = 4 s.
    time.sleep(max(0.0, t_sitl + 6.5 - time.monotonic()))
    procs.stop(mp, grace=10)  # SIGINT: MAVProxy unloads its modules and closes the log
    log = mp.log()
    assert "Failed to load module" not in log, log  # its headless imports are all installed
    assert tlog.exists() and tlog.stat().st_size > 10_000, list(state.iterdir())

    out = mavlogdump(dialect_dir, tlog, "--format", "json", "--show-source")
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    by_type = {}
    for r in rows:
        by_type.setdefault(r["meta"]["type"], []).append(r)
    for name in support.FTC_NAMES:
        got = by_type.get(name, [])
        assert len(got) >= 20, f"{name}: {len(got)} in the tlog; types {sorted(by_type)}"
        assert all((r["meta"]["srcSystem"], r["meta"]["srcComponent"]) == (1, support.COMPANION_COMP) for r in got)
    truth = by_type.get("FTC_FAULT_TRUTH", [])
    assert len(truth) >= 30, len(truth)
    assert all(r["meta"]["srcComponent"] == 1 for r in truth)
    before = [r["data"] for r in truth if r["data"]["time_usec"] < 3_900_000]
    after = [r["data"] for r in truth if r["data"]["time_usec"] > 4_100_000]
    assert before and all(d["fault_count"] == 0 for d in before)
    assert after and all(d["fault_count"] == 1 for d in after)
    d = after[-1]
    assert (d["unit"][0], d["index"][0], d["kind"][0]) == (0, 2, 1), d
    assert abs(d["onset_s"][0] - 4.0) < 1e-3 and abs(d["magnitude"][0] - 0.15) < 1e-6, d
    srcs = {(r["meta"]["srcSystem"], r["meta"]["srcComponent"]) for r in by_type["HEARTBEAT"]}
    assert {(1, 1), (1, support.COMPANION_COMP)} <= srcs, srcs
    st = [r["data"] for r in by_type["FTC_STATUS"]]
    assert all(0 <= x["state"] <= 4 and x["output_mode"] == 0 for x in st)

    # Stock mavlogdump (no --dialect: pymavlink's default) reads the same log without failing.
    out = mavlogdump(dialect_dir, tlog, "--types", "HEARTBEAT,NAMED_VALUE_FLOAT", dialect=False)
    assert "HEARTBEAT" in out and "FTC_STATE" in out

    assert sitl.poll() is None and comp.poll() is None


async def _mavsdk_session(port, xml_text):
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
    from mavsdk.plugins.mavlink_direct import MavlinkMessage

    res = {}
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as sdk:
        res["version"] = await sdk.version()
        # The SITL listens (udpin): MAVSDK must be the side that sends first.
        await sdk.add_any_connection(f"udpout://127.0.0.1:{port}")
        system = await sdk.first_autopilot(timeout_s=10.0)
        assert system is not None, "MAVSDK found no autopilot within 10 s"
        # MAVSDK can discover the system from its 250 Hz telemetry before the 1 Hz
        # HEARTBEAT that gives the autopilot and vehicle types: wait for those (bounded).
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            res["connected"] = await system.is_connected()
            res["autopilot"] = await system.autopilot_type()
            res["vehicle"] = await system.vehicle_type()
            if res["connected"] and int(res["vehicle"]) == 2:
                break
            await asyncio.sleep(0.1)
        res["sysid"] = await system.get_system_id()
        tel = TelemetryAsync(system)
        att = []

        async def attitudes():
            async for a in tel.subscribe_attitude_euler():
                att.append(a)
                if len(att) >= 20:
                    return

        await asyncio.wait_for(attitudes(), 5.0)
        res["attitude"] = att

        md = MavlinkDirectAsync(system)
        await md.load_custom_xml(xml_text)

        async def first(name, n=3, pred=lambda j: True):
            got = []
            async for msg in md.subscribe_message(name):
                j = json.loads(msg.fields_json)
                if pred(j):
                    got.append((msg.system_id, msg.component_id, j))
                    if len(got) >= n:
                        return got

        res["ftc_status"] = await asyncio.wait_for(first("FTC_STATUS"), 5.0)
        res["truth0"] = await asyncio.wait_for(first("FTC_FAULT_TRUTH", 1), 5.0)

        def inject(params):
            f = {"target_system": 1, "target_component": 1, "command": support.MAV_CMD_FTC_INJECT_FAULT, "confirmation": 0}
            f.update({f"param{i + 1}": v for i, v in enumerate(params)})
            return MavlinkMessage(
                message_name="COMMAND_LONG", system_id=0, component_id=0,
                target_system_id=1, target_component_id=1, fields_json=json.dumps(f),
            )

        # Loss of effectiveness (kind 4) on surface 2: eta 1.5 is refused, 0.5 accepted.
        ack_bad = await asyncio.wait_for(md.send_command(inject([0, 2, 4, 1.5, 0, 0, 0])), 10.0)
        ack_ok = await asyncio.wait_for(md.send_command(inject([0, 2, 4, 0.5, 0, 0, 0])), 10.0)
        res["ack_bad"] = json.loads(ack_bad.fields_json)
        res["ack_ok"] = json.loads(ack_ok.fields_json)
        res["truth1"] = await asyncio.wait_for(first("FTC_FAULT_TRUTH", 1, lambda j: j["fault_count"] >= 1), 3.0)
        res["still_connected"] = await system.is_connected()
    return res


def test_mavsdk_connects_and_reads_telemetry(free_port, procs, mavftc_bin, tmp_path):
    try:
        import mavsdk  # noqa: F401
        from mavsdk.asyncio import Mavsdk  # noqa: F401
    except ImportError as e:  # pragma: no cover
        pytest.fail(f"mavsdk not importable ({e}): run scripts/setup-python.sh")
    port = free_port()
    sitl = start_sitl(procs, mavftc_bin, port, tmp_path)
    comp = start_companion(procs, mavftc_bin, port, tmp_path)
    xml = support.DIALECT_XML.read_text()
    res = asyncio.run(asyncio.wait_for(_mavsdk_session(port, xml), 60.0))

    assert re.match(r"v4\.", res["version"]), res["version"]
    assert res["connected"] is True
    assert res["sysid"] == 1
    assert int(res["autopilot"]) == 3, res["autopilot"]  # mavsdk.Autopilot.GENERIC
    assert int(res["vehicle"]) == 2, res["vehicle"]  # mavsdk.Vehicle.FIXED_WING
    att = res["attitude"]
    assert len(att) == 20
    for a in att:
        assert all(math.isfinite(x) and abs(x) <= 180 for x in (a.roll_deg, a.pitch_deg, a.yaw_deg)), a
    ts = [a.timestamp_us for a in att]
    assert ts == sorted(ts) and ts[-1] > ts[0], ts

    for sysid, compid, j in res["ftc_status"]:
        assert (sysid, compid) == (1, support.COMPANION_COMP)
        assert 0 <= j["state"] <= 4 and j["output_mode"] == 0 and j["time_usec"] > 0
    sysid, compid, j = res["truth0"][0]
    assert (sysid, compid) == (1, 1) and j["fault_count"] == 0
    assert res["ack_bad"]["result"] == support.MAV_RESULT_DENIED, res["ack_bad"]
    assert res["ack_ok"]["result"] == support.MAV_RESULT_ACCEPTED, res["ack_ok"]
    _, _, j = res["truth1"][0]
    assert j["fault_count"] == 1 and (j["unit"][0], j["index"][0], j["kind"][0]) == (0, 2, 4), j
    assert abs(j["magnitude"][0] - 0.5) < 1e-6, j
    assert res["still_connected"] is True
    assert sitl.poll() is None and comp.poll() is None


def test_sitl_stops_after_its_duration(procs, mavftc_bin, tmp_path):
    """--duration is simulated seconds; with --speedup 100 every run takes well under 1 s."""
    for d in (1, 2, 3, 5, 10, 12):
        summary = tmp_path / f"sitl-{d}.json"
        p = procs.start(
            f"sitl-{d}",
            [
                mavftc_bin, "sitl", "--listen", "udpin:127.0.0.1:0", "--speedup", 100,
                "--duration", d, "--summary-json", summary,
            ],
        )
        try:
            rc = p.wait(3.0)
        except subprocess.TimeoutExpired:
            procs.stop(p)
            pytest.fail(f"mavftc sitl --duration {d} still running after 3 s wall")
        assert rc == 0, p.tail()
        sim = support.read_json(summary)["sim_time_s"]
        assert abs(sim - d) < 2e-3, (d, sim)
