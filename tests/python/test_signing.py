"""MAVLink 2 signing against real pymavlink.

The Rust side (crates/link/src/signing.rs unit tests) checks that our signer produces, byte
for byte, the signed frames in fixtures/signing_vectors.txt and that our verifier accepts them
and refuses tampered or replayed ones. This file checks that the fixture is what pymavlink
produces today (regenerating it in memory with gen_signing_vectors.py) and that pymavlink's
own verifier, with the same key, accepts those frames and refuses tampered, replayed,
wrong-key and (when signing is required) unsigned ones — so the frames our signer writes are
frames pymavlink accepts. The live interop with `mavftc run` comes with the wiring of signing
into the companion's parser and sender.
"""

from __future__ import annotations

import gen_signing_vectors as gen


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
