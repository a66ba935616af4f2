"""MAVLink 2 signing against real pymavlink.

The Rust side (crates/link/src/signing.rs unit tests) checks that our signer produces, byte
for byte, the signed frames in fixtures/signing_vectors.txt and that our verifier accepts them
and refuses tampered or replayed ones. This file checks that the fixture is what pymavlink
produces today (regenerating it in memory with gen_signing_vectors.py) and that pymavlink's
own verifier, with the same key, accepts those frames and refuses tampered, replayed,
wrong-key and (when signing is required) unsigned ones — so the frames our signer writes are
frames pymavlink accepts.

Live interop with `mavftc run --mode rates` keyed with `companion.signing_key_file` and
`companion.require_signing=true`: pymavlink as a signing autopilot (same key) gets signed
setpoints back that its verifier accepts, and the companion accepts its signed HEARTBEAT and
HIGHRES_IMU; pymavlink unsigned, or signing with another key, gets no setpoint and its
frames are counted as refused.
"""

from __future__ import annotations

import os
import subprocess

import gen_signing_vectors as gen
import pytest
import support
from test_companion_interop import AP_COMP, AP_SYS, FakeAutopilot


def _rows():
    rows = []
    for line in gen.FIXTURE.read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, key, link, ts, unsigned, signed = line.split()
        rows.append((name, bytes.fromhex(key), int(link), int(ts), bytes.fromhex(unsigned),
                     bytes.fromhex(signed)))
    return rows


def _receiver(mod, key, allow_unsigned=None, timestamp=0):
    mav = mod.MAVLink(None, srcSystem=255, srcComponent=190)
    mav.signing.secret_key = key
    mav.signing.timestamp = timestamp
    mav.signing.allow_unsigned_callback = allow_unsigned
    mav.robust_parsing = True
    return mav


def _decode(mav, frame):
    """The messages pymavlink's parser yields for `frame` (bad ones come back as BAD_DATA)."""
    out = mav.parse_buffer(frame) or []
    return [m for m in out if m.get_type() != "BAD_DATA"]


def test_fixture_is_what_pymavlink_produces(mavftc_mod):
    lines = [ln for ln in gen.FIXTURE.read_text().splitlines() if not ln.startswith("#")]
    assert lines == gen.vectors(mavftc_mod)
    assert len(lines) >= 6


def test_pymavlink_accepts_the_signed_frames(mavftc_mod):
    for name, key, link, ts, _unsigned, signed in _rows():
        mav = _receiver(mavftc_mod, key, timestamp=ts)
        msgs = _decode(mav, signed)
        assert [m.get_type().lower() for m in msgs] == [name], name
        assert mav.signing.goodsig_count == 1
        # Replayed: same stream, same timestamp.
        assert _decode(mav, signed) == [], name


def test_pymavlink_refuses_tampered_and_wrong_key(mavftc_mod):
    for name, key, _link, ts, _unsigned, signed in _rows():
        for i in (5, 12, len(signed) - 15, len(signed) - 10, len(signed) - 1):
            bad = bytearray(signed)
            bad[i] ^= 0x40
            mav = _receiver(mavftc_mod, key, timestamp=ts)
            assert _decode(mav, bytes(bad)) == [], f"{name} byte {i}"
        other = bytes(32)
        assert _decode(_receiver(mavftc_mod, other, timestamp=ts), signed) == [], name


def test_unsigned_refused_when_required_except_radio_status(mavftc_mod):
    radio_status = 109
    for name, key, _link, _ts, unsigned, _signed in _rows():
        mav = _receiver(mavftc_mod, key, allow_unsigned=lambda _m, msg_id: msg_id == radio_status)
        got = _decode(mav, unsigned)
        if name == "radio_status":
            assert [m.get_type() for m in got] == ["RADIO_STATUS"]
        else:
            assert got == [], name


# --- live interop with `mavftc run` ---


def _start_keyed_companion(procs, mavftc_bin, port, tmp_path, key_file, duration, name):
    summary = tmp_path / f"{name}.json"
    p = procs.start(
        name,
        [
            mavftc_bin, "run", "--connect", f"udpout:127.0.0.1:{port}", "--mode", "rates",
            "--duration", duration, "--summary-json", summary,
            "--set", f"companion.signing_key_file={key_file}",
            "--set", "companion.require_signing=true",
            "--set", "companion.signing_link_id=4",
        ],
    )
    return p, summary


def _finish(procs, p, summary, timeout=10.0):
    try:
        rc = p.wait(timeout)
    except subprocess.TimeoutExpired:
        rc = procs.stop(p)
        pytest.fail(f"companion did not stop by its --duration (rc {rc}):\n{p.tail()}")
    assert rc == 0, f"companion exited {rc}:\n{p.tail()}"
    return support.read_json(summary)


@pytest.fixture
def key_file(tmp_path):
    key = os.urandom(32)
    f = tmp_path / "signing.key"
    f.write_bytes(key)
    return key, f


def _autopilot(free_port):
    port = free_port()
    conn = support.connect(f"udpin:127.0.0.1:{port}", "mavftc", AP_SYS, AP_COMP)
    return port, conn


def test_pymavlink_signed_autopilot_gets_signed_setpoints(
    mavftc_mod, free_port, procs, mavftc_bin, tmp_path, key_file
):
    key, kf = key_file
    port, conn = _autopilot(free_port)
    try:
        conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None)
        p, sp = _start_keyed_companion(procs, mavftc_bin, port, tmp_path, kf, 3.5, "signed")
        ap = FakeAutopilot(conn, seed=11)
        ap.wait_for_companion()
        ap.run(5.0, proc=p)
        summary = _finish(procs, p, sp)
        sig = conn.mav.signing
    finally:
        conn.close()
    got = [m for m in ap.col.msgs if m.get_type() != "BAD_DATA"]
    setpoints = [m for m in got if m.get_type() == "SET_ATTITUDE_TARGET"]
    s = summary["signing"]
    print(f"pymavlink: {len(got)} messages ({len(setpoints)} setpoints), good signatures "
          f"{sig.goodsig_count}, bad {sig.badsig_count}, unsigned {sig.unsigned_count}; "
          f"companion: {s}")
    assert len(setpoints) > 200, len(setpoints)
    # Every frame of the companion signed (link id 4) and verified by pymavlink.
    assert all(m._signed and m._link_id == 4 for m in got)
    assert sig.goodsig_count >= len(got) and sig.badsig_count == 0
    assert sig.unsigned_count == 0
    # The companion accepted pymavlink's signed frames, refused none.
    assert s["required"] and s["signed_ok"] == summary["messages_in"] > 500
    assert s["refused_unsigned"] == s["bad_signature"] == s["replayed"] == 0
    assert s["frames_signed"] == summary["messages_out"]
    assert summary["autopilot"] is not None


@pytest.mark.parametrize("how", ["unsigned", "wrong_key"])
def test_unsigned_and_wrongly_signed_pymavlink_frames_are_refused(
    how, mavftc_mod, free_port, procs, mavftc_bin, tmp_path, key_file
):
    _key, kf = key_file
    port, conn = _autopilot(free_port)
    try:
        p, sp = _start_keyed_companion(procs, mavftc_bin, port, tmp_path, kf, 2.5, how)
        ap = FakeAutopilot(conn, seed=12)
        # Without a key pymavlink takes the companion's signed frames unchecked.
        ap.wait_for_companion()
        if how == "wrong_key":
            conn.setup_signing(bytes(range(32)), sign_outgoing=True)
        ap.run(4.0, proc=p)
        summary = _finish(procs, p, sp)
    finally:
        conn.close()
    s = summary["signing"]
    c = summary["counters"]
    setpoints = [m for m in ap.col.msgs if m.get_type() == "SET_ATTITUDE_TARGET"]
    print(f"{how}: setpoints heard {len(setpoints)}, sent {c['setpoints_sent']}, "
          f"gyro samples {c['gyro_samples']}, messages in {summary['messages_in']}; {s}")
    assert setpoints == [] and c["setpoints_sent"] == 0
    assert c["gyro_samples"] == 0 and summary["autopilot"] is None
    assert summary["messages_in"] == 0
    if how == "unsigned":
        assert s["refused_unsigned"] > 300 and s["bad_signature"] == 0
    else:
        assert s["bad_signature"] > 300
        assert s["refused_unsigned"] >= 1  # the heartbeat sent before the key was set
