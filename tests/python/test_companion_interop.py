"""`mavftc run` (the companion) against pymavlink playing the autopilot.

pymavlink listens on udpin:127.0.0.1:P, the companion connects with udpout. The fake
autopilot (system id 42, so "system id = the autopilot's" is visible) sends HEARTBEAT
(fixed wing, MAV_AUTOPILOT_GENERIC), HIGHRES_IMU at 200 Hz with increasing time_usec,
SERVO_OUTPUT_RAW (1500 us on channels 1-5), ATTITUDE and ATTITUDE_TARGET, answers
SET_MESSAGE_INTERVAL with COMMAND_ACK, and decodes what the companion publishes.
"""

import importlib
import math
import random
import subprocess
import time

import pytest

import support
from support import Collector, connect, f32, is_nan

AP_SYS = 42
AP_COMP = 1
TICK_S = 0.005  # 200 Hz
TARGET_RATES = (0.02, -0.01, 0.005)  # ATTITUDE_TARGET body rates (rad/s)


class FakeAutopilot:
    """pymavlink as a fixed-wing autopilot; seeded, paced by the wall clock."""

    def __init__(self, conn, seed: int, t0_us: int = 20_000_000):
        self.conn = conn
        self.mav = conn.mav
        self.mod = importlib.import_module(type(conn.mav).__module__)
        self.rng = random.Random(seed)
        self.col = Collector(conn)
        self.col.on_msg = self._on_msg
        self.recv_t: list[float] = []  # local receive time of col.msgs[i]
        self.t_us = t0_us
        self.last_imu_us = None
        self.sent_imu: dict[int, tuple] = {}  # time_usec -> gyro as sent (float32)
        self.k = 0
        self.next_hb = 0.0
        self.gyro_paused = False
        self.interval_requests = []

    # -- inbound --
    def _on_msg(self, m):
        self.recv_t.append(time.monotonic())
        if m.get_type() == "COMMAND_LONG" and m.command == support.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.interval_requests.append(m)
            self.mav.command_ack_send(
                m.command,
                support.MAV_RESULT_ACCEPTED,
                0,
                0,
                m.get_srcSystem(),
                m.get_srcComponent(),
            )

    def wait_for_companion(self, timeout: float = 10.0):
        """udpin can only answer once the companion has spoken (its 1 Hz HEARTBEAT)."""
        hb = self.col.wait_for(
            lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == support.COMPANION_COMP,
            timeout,
            "companion HEARTBEAT",
        )
        self.heartbeat()
        return hb

    # -- outbound --
    def heartbeat(self):
        m = self.mod
        self.mav.heartbeat_send(
            m.MAV_TYPE_FIXED_WING,
            m.MAV_AUTOPILOT_GENERIC,
            m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | m.MAV_MODE_FLAG_SAFETY_ARMED,
            0,
            m.MAV_STATE_ACTIVE,
        )
        self.next_hb = time.monotonic() + 1.0

    def gyro(self):
        t = self.t_us * 1e-6
        g = self.rng.gauss
        return (
            f32(0.05 * math.sin(2 * math.pi * 0.5 * t) + g(0, 0.002)),
            f32(0.02 * math.cos(2 * math.pi * 0.3 * t) + g(0, 0.002)),
            f32(0.01 + g(0, 0.002)),
        )

    def send_imu(self, time_us, gyro):
        self.mav.highres_imu_send(
            time_us, 0.0, 0.0, -9.80665, gyro[0], gyro[1], gyro[2],
            0.2, 0.0, 0.4, 1013.0, 0.0, 100.0, 25.0, 0x3F,
        )

    def tick(self):
        """One 5 ms step of telemetry."""
        if time.monotonic() >= self.next_hb:
            self.heartbeat()
        self.t_us += int(TICK_S * 1e6)
        t_ms = self.t_us // 1000
        if self.k % 4 == 0:
            self.mav.attitude_target_send(t_ms, 0, [1.0, 0.0, 0.0, 0.0], *TARGET_RATES, 0.5)
        self.mav.servo_output_raw_send(
            self.t_us & 0xFFFFFFFF, 0, 1500, 1500, 1500, 1500, 1500, 0, 0, 0
        )
        if not self.gyro_paused:
            gyro = self.gyro()
            # HIGHRES_IMU first: ATTITUDE (same time stamp) also carries rates, and the
            # companion drops a second sample with a time it has already used.
            self.send_imu(self.t_us, gyro)
            self.sent_imu[self.t_us] = gyro
            self.last_imu_us = self.t_us
            if self.k % 4 == 0:
                t = self.t_us * 1e-6
                self.mav.attitude_send(
                    t_ms, 0.1 * math.sin(t), 0.05, 0.3, gyro[0], gyro[1], gyro[2]
                )
        self.k += 1

    def run(self, seconds: float, proc=None, events=()):
        """Stream for `seconds` (or until proc exits); events: [(t_offset_s, fn(self))]."""
        events = sorted(events, key=lambda e: e[0])
        t0 = time.monotonic()
        nxt = t0
        while time.monotonic() - t0 < seconds:
            if proc is not None and proc.poll() is not None:
                break
            while events and time.monotonic() - t0 >= events[0][0]:
                events.pop(0)[1](self)
            self.tick()
            nxt += TICK_S
            if time.monotonic() - nxt > 0.05:
                nxt = time.monotonic()  # fell behind: do not burst
            while True:
                left = nxt - time.monotonic()
                if left <= 0:
                    break
                self.col.drain(left)
        self.col.drain(0.2)


def start_companion(procs, mavftc_bin, port, tmp_path, duration, mode="monitor", name="companion"):
    summary = tmp_path / f"{name}.json"
    p = procs.start(
        name,
        [
            mavftc_bin, "run", "--connect", f"udpout:127.0.0.1:{port}",
            "--mode", mode, "--duration", duration, "--summary-json", summary,
        ],
    )
    return p, summary


def finish(procs, p, summary, timeout=10.0):
    """Wait for the companion to stop by its --duration; return its summary."""
    try:
        rc = p.wait(timeout)
    except subprocess.TimeoutExpired:
        rc = procs.stop(p)
        pytest.fail(f"companion did not stop by its --duration (rc after SIGINT {rc}):\n{p.tail()}")
    assert rc == 0, f"companion exited {rc}:\n{p.tail()}"
    assert summary.exists(), f"no summary JSON:\n{p.tail()}"
    return support.read_json(summary)


def ftc_time_ok(ap, msgs, what):
    bad = [m.time_usec for m in msgs if m.time_usec not in ap.sent_imu]
    assert not bad, f"{what}.time_usec not a HIGHRES_IMU time we sent: {bad[:5]}"


@pytest.fixture
def autopilot(mavftc_mod, free_port):
    port = free_port()
    conn = connect(f"udpin:127.0.0.1:{port}", "mavftc", AP_SYS, AP_COMP)
    yield port, conn
    conn.close()


def test_companion_ftc_messages_decode_with_generated_dialect(autopilot, procs, mavftc_bin, tmp_path):
    port, conn = autopilot
    duration = 4.0
    p, summary_path = start_companion(procs, mavftc_bin, port, tmp_path, duration)
    ap = FakeAutopilot(conn, seed=1)
    hb = ap.wait_for_companion()
    ap.run(duration + 2.0, proc=p)
    summary = finish(procs, p, summary_path)
    col = ap.col

    # Companion identity.
    assert hb.type == support.MAV_TYPE_ONBOARD_CONTROLLER
    assert hb.autopilot == support.MAV_AUTOPILOT_INVALID
    assert hb.get_srcComponent() == support.COMPANION_COMP
    assert hb.mavlink_version == 3
    hbs = col.of("HEARTBEAT")
    assert len(hbs) >= 3, "companion HEARTBEAT is 1 Hz"
    # Until it knows the autopilot it may use system 1; afterwards the autopilot's id.
    assert hbs[-1].get_srcSystem() == AP_SYS, [m.get_srcSystem() for m in hbs]

    # Stream requests, targeted at us, each answered once.
    reqs = ap.interval_requests
    assert {int(r.param1) for r in reqs} >= {105, 30, 36, 83}, [r.param1 for r in reqs]
    for r in reqs:
        assert (r.target_system, r.target_component) == (AP_SYS, AP_COMP)
        assert r.param2 > 0
    assert summary["counters"]["interval_acks_accepted"] == 12, summary["counters"]  # 7 fast + 5 slow streams

    for name in support.FTC_NAMES:
        assert col.of(name, support.COMPANION_COMP), f"no {name} decoded"
    status = col.of("FTC_STATUS")
    act = col.of("FTC_ACTUATOR_HEALTH")
    sens = col.of("FTC_SENSOR_HEALTH")
    ctrl = col.of("FTC_CONTROL")
    for name, ms in zip(support.FTC_NAMES, (status, act, sens, ctrl)):
        ftc_time_ok(ap, ms, name)
        for m in ms:
            assert m.get_srcSystem() == AP_SYS and m.get_srcComponent() == support.COMPANION_COMP
    # ~10 Hz over the run.
    assert 0.5 * 10 * (duration - 1) <= len(status) <= 1.5 * 10 * duration, len(status)
    times = [m.time_usec for m in status]
    assert times == sorted(times), "FTC_STATUS time_usec went backwards"

    for m in status:
        assert 0 <= m.state <= 4
        assert m.output_mode == 0, "monitor mode must report FTC_OUTPUT_MODE_MONITOR"
        assert -1 <= m.blamed_element <= 10
        assert 0 <= m.fault_flags < (1 << 13)
        assert not (m.fault_flags & 2048), "TELEMETRY_LOSS while telemetry streams"
        assert all(math.isfinite(x) for x in list(m.fault_estimate) + list(m.residual))
        assert math.isfinite(m.residual_norm) and m.residual_norm >= 0
        # No invalid value is declared for the threshold: never NaN (+inf: detection off).
        assert not is_nan(m.residual_threshold) and m.residual_threshold > 0, m

    for m in act:
        assert m.surface_count == 5
        assert all(math.isfinite(x) for x in m.effectiveness[:5]), m.effectiveness
        assert all(is_nan(x) for x in m.effectiveness[5:]), m.effectiveness
        assert all(is_nan(x) for x in m.stuck_position[5:]), m.stuck_position
        assert list(m.health_flags[5:]) == [0, 0, 0], m.health_flags

    for m in sens:
        y = ap.sent_imu[m.time_usec]
        for i in range(3):
            # corrected = y - bias, on the sample this report is for.
            assert abs(m.corrected_rates[i] + m.gyro_bias[i] - y[i]) < 1e-5, (m, y)
        assert not (m.flags & 32), "STALE while telemetry streams"

    # Monitor: the reference is the autopilot's own ATTITUDE_TARGET rates.
    for m in ctrl[1:]:
        assert [f32(x) for x in m.reference_rates] == [f32(x) for x in TARGET_RATES], m
        assert all(math.isfinite(x) for x in m.setpoint_rates)
        assert all(abs(x) <= 3.0 + 1e-6 for x in m.setpoint_rates)

    # NAMED_VALUE_FLOAT mirrors FTC_STATUS of the same report.
    nvf = col.of("NAMED_VALUE_FLOAT")
    assert {m.name for m in nvf} == support.NAMED_VALUES
    seq = [m for m in col.msgs if m.get_type() in ("FTC_STATUS", "NAMED_VALUE_FLOAT")]
    checked = 0
    for i, m in enumerate(seq):
        if m.get_type() != "FTC_STATUS":
            continue
        vals = {}
        for n in seq[i + 1 : i + 7]:
            if n.get_type() == "NAMED_VALUE_FLOAT":
                vals[n.name] = n.value
        if set(vals) != support.NAMED_VALUES:
            continue
        assert vals["FTC_STATE"] == m.state
        assert vals["FTC_RES"] == m.residual_norm
        assert vals["FTC_THR"] == m.residual_threshold or (is_nan(vals["FTC_THR"]) and is_nan(m.residual_threshold))
        assert [vals["FTC_FP"], vals["FTC_FQ"], vals["FTC_FR"]] == list(m.fault_estimate)
        checked += 1
    assert checked >= len(status) - 2

    texts = [m.text for m in col.of("STATUSTEXT", support.COMPANION_COMP)]
    assert any(f"found generic autopilot (sys {AP_SYS} comp {AP_COMP})" in t for t in texts), texts
    assert not col.of("SET_ATTITUDE_TARGET"), "monitor mode must never command"

    f, c = summary["frames"], summary["counters"]
    assert f["crc_errors"] == 0 and f["unknown_ids"] == 0 and f["malformed"] == 0, f
    assert c["rejected_values"] == 0 and c["duplicates"] == 0 and c["out_of_order"] == 0, c
    assert c["setpoints_sent"] == 0
    assert c["gyro_samples"] >= 0.9 * len([t for t in ap.sent_imu if t <= max(times)]), (c, len(ap.sent_imu))
    assert summary["autopilot"] == f"Other sys {AP_SYS} comp {AP_COMP}", summary["autopilot"]


def test_stock_pymavlink_without_our_dialect(free_port, procs, mavftc_bin, tmp_path):
    """A GCS/autopilot on stock pymavlink (common.xml) decodes our standard messages and
    reports ours as UNKNOWN_<id>, without errors."""
    from pymavlink.dialects.v20 import common

    assert 43000 not in common.mavlink_map
    port = free_port()
    conn = connect(f"udpin:127.0.0.1:{port}", "common", AP_SYS, AP_COMP)
    try:
        duration = 3.0
        p, summary_path = start_companion(procs, mavftc_bin, port, tmp_path, duration)
        ap = FakeAutopilot(conn, seed=3)
        hb = ap.wait_for_companion()
        ap.run(duration + 2.0, proc=p)
        summary = finish(procs, p, summary_path)
    finally:
        conn.close()
    col = ap.col
    types = {m.get_type() for m in col.msgs}
    assert hb.type == support.MAV_TYPE_ONBOARD_CONTROLLER and hb.autopilot == support.MAV_AUTOPILOT_INVALID
    assert {"HEARTBEAT", "STATUSTEXT", "NAMED_VALUE_FLOAT", "COMMAND_LONG"} <= types, types
    for i in support.FTC_IDS:
        assert f"UNKNOWN_{i}" in types, types
    assert not any(t.startswith("FTC_") for t in types), types
    assert "BAD_DATA" not in types, [m for m in col.msgs if m.get_type() == "BAD_DATA"][:3]
    assert {m.name for m in col.of("NAMED_VALUE_FLOAT")} == support.NAMED_VALUES
    assert any("found generic autopilot" in m.text for m in col.of("STATUSTEXT"))
    # pymavlink returns MAVLink_unknown before it fills the header (get_srcComponent() is
    # 0), but keeps the whole frame in .data: check our header there.
    unknown = [m for m in col.msgs if m.get_type() == "UNKNOWN_43000"]
    for m in unknown:
        frame = bytes(m.data)
        assert frame[0] == 0xFD and frame[5] == AP_SYS and frame[6] == support.COMPANION_COMP, frame[:10]
        assert int.from_bytes(frame[7:10], "little") == 43000
    # The companion worked the same for a stock peer.
    assert summary["counters"]["interval_acks_accepted"] == 12  # 7 fast + 5 slow streams
    assert summary["counters"]["gyro_samples"] > 100


def test_bad_input_is_counted_and_survived(autopilot, procs, mavftc_bin, tmp_path):
    port, conn = autopilot
    duration = 4.0
    p, summary_path = start_companion(procs, mavftc_bin, port, tmp_path, duration)
    ap = FakeAutopilot(conn, seed=4)
    ap.wait_for_companion()
    bad_times = {}

    def inject(a: FakeAutopilot):
        mav = a.mav
        last = a.last_imu_us
        # 1. CRC corrupted: a HEARTBEAT and a HIGHRES_IMU (whose time must never be used).
        for msg in (
            mav.heartbeat_encode(1, 0, 0, 0, 4),
            mav.highres_imu_encode(last + 1111, 0, 0, -9.8, 0.01, 0.01, 0.01, 0, 0, 0, 0, 0, 0, 0, 0x3F),
        ):
            buf = bytearray(msg.pack(mav))
            buf[-1] ^= 0xFF
            a.conn.write(bytes(buf))
        bad_times["crc"] = last + 1111
        # 2. An id no dialect defines.
        a.conn.write(support.raw_v2_frame(47000, bytes(range(12)), AP_SYS, AP_COMP, seq=7, crc_extra=0x5A))
        # 3. Garbage between frames.
        a.conn.write(b"\x00\x11garbage\x22")
        # 4. NaN and absurd (1e6 rad/s) gyro.
        a.send_imu(last + 2222, (float("nan"), 0.0, 0.0))
        a.send_imu(last + 3333, (0.0, 1e6, 0.0))
        bad_times["nan"] = last + 2222
        bad_times["absurd"] = last + 3333
        # 5. Duplicate of the last sample, and one older than it.
        a.send_imu(last, a.sent_imu[last])
        a.send_imu(last - 2500, (0.0, 0.0, 0.0))
        bad_times["reversed"] = last - 2500
        bad_times["at"] = last

    ap.run(duration + 2.0, proc=p, events=[(1.2, inject)])
    summary = finish(procs, p, summary_path)
    assert bad_times, "injection did not run"
    f, c = summary["frames"], summary["counters"]
    assert f["crc_errors"] >= 1, f
    assert f["unknown_ids"] >= 1, f
    assert f["bytes_skipped"] >= 1, f
    assert c["rejected_values"] >= 2, c
    assert c["duplicates"] >= 1, c
    assert c["out_of_order"] >= 1, c

    ftc = [m for m in ap.col.msgs if m.get_type() in support.FTC_NAMES]
    used = {m.time_usec for m in ftc}
    for what in ("crc", "nan", "absurd", "reversed"):
        assert bad_times[what] not in used, f"{what} sample reached the estimator"
    ftc_time_ok(ap, ftc, "FTC_*")
    for m in ap.col.of("FTC_SENSOR_HEALTH"):
        assert all(math.isfinite(x) for x in list(m.corrected_rates) + list(m.gyro_bias)), m
    # It kept working after the bad input.
    later = [m for m in ap.col.of("FTC_STATUS") if m.time_usec > bad_times["at"] + 100_000]
    assert len(later) >= 3, "FTC_STATUS stopped after the bad input"


def test_rates_mode_setpoints_and_telemetry_loss(autopilot, procs, mavftc_bin, tmp_path):
    """--mode rates: SET_ATTITUDE_TARGET (body rates) at the gyro rate while telemetry is
    fresh; none while it is lost (FTC_OUTPUT_MODE_INHIBITED, TELEMETRY_LOSS, STATUSTEXT)."""
    port, conn = autopilot
    duration = 4.5
    p, summary_path = start_companion(procs, mavftc_bin, port, tmp_path, duration, mode="rates")
    ap = FakeAutopilot(conn, seed=5)
    ap.wait_for_companion()
    marks = {}

    def pause(a):
        a.gyro_paused = True
        marks["pause"] = time.monotonic()

    def resume(a):
        a.gyro_paused = False
        marks["resume"] = time.monotonic()

    ap.run(duration + 2.0, proc=p, events=[(1.5, pause), (2.5, resume)])
    summary = finish(procs, p, summary_path)
    col = ap.col
    sp = [(t, m) for t, m in zip(ap.recv_t, col.msgs) if m.get_type() == "SET_ATTITUDE_TARGET"]
    assert len(sp) > 200, len(sp)
    for _, m in sp:
        assert (m.target_system, m.target_component) == (AP_SYS, AP_COMP)
        assert m.type_mask & 128, "attitude must be ignored"
        assert not (m.type_mask & 0b111), "body rates must be used"
        rates = (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate)
        assert all(math.isfinite(x) and abs(x) <= 3.0 + 1e-6 for x in rates)
    quiet = [t for t, _ in sp if marks["pause"] + 0.35 < t < marks["resume"]]
    assert not quiet, f"{len(quiet)} setpoints sent while telemetry was lost"
    assert any(t > marks["resume"] + 0.2 for t, _ in sp), "setpoints did not resume"

    st = [(t, m) for t, m in zip(ap.recv_t, col.msgs) if m.get_type() == "FTC_STATUS"]
    fresh = [m for t, m in st if t < marks["pause"]]
    lost = [m for t, m in st if marks["pause"] + 0.35 < t < marks["resume"]]
    back = [m for t, m in st if t > marks["resume"] + 0.5]
    assert fresh and all(m.output_mode == 1 for m in fresh), [m.output_mode for m in fresh]
    assert lost, "no FTC_STATUS while telemetry was lost"
    assert all(m.output_mode == 3 and m.fault_flags & 2048 for m in lost), [(m.output_mode, m.fault_flags) for m in lost]
    assert back and all(m.output_mode == 1 for m in back)
    sens_lost = [m for t, m in zip(ap.recv_t, col.msgs) if m.get_type() == "FTC_SENSOR_HEALTH" and marks["pause"] + 0.35 < t < marks["resume"]]
    assert sens_lost and all(m.flags & 32 for m in sens_lost)
    texts = [m.text for m in col.of("STATUSTEXT", support.COMPANION_COMP)]
    assert any("telemetry lost" in t for t in texts), texts
    assert any("telemetry back" in t for t in texts), texts

    # FTC_CONTROL.setpoint_rates is what was last sent (while sending).
    last_sp = None
    matched = 0
    for m in col.msgs:
        if m.get_type() == "SET_ATTITUDE_TARGET":
            last_sp = (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate)
        elif m.get_type() == "FTC_CONTROL" and last_sp is not None:
            if tuple(m.setpoint_rates) == last_sp:
                matched += 1
    assert matched >= 0.8 * len(col.of("FTC_CONTROL")), (matched, len(col.of("FTC_CONTROL")))

    c = summary["counters"]
    assert c["telemetry_losses"] >= 1, c
    assert c["gap_resets"] >= 1, c
    # Every setpoint sent arrived (loopback UDP), none invented.
    assert len(sp) <= c["setpoints_sent"] <= len(sp) * 1.01 + 2, (c, len(sp))
