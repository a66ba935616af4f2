"""tlogs between mavftc and pymavlink, both ways.

1. Every shared ArduPlane tlog (`$MAVFTC_SHARED/data/arduplane` or `<repo>/../shared/...`;
   skipped with a message if absent): the per-id message counts of `mavftc replay --json`
   (its reader's `tlog.by_id`, decoded and unknown ids alike) equal pymavlink's (ardupilotmega
   dialect), and neither sees bad data.
2. A tlog written by `mavftc run --tlog` (built-in SITL) reads in pymavlink with our dialect:
   no bad data, the SITL's telemetry and the companion's own messages are there, the count
   equals mavftc's own reader's.
3. A tlog written by pymavlink's `setup_logfile` (a GCS on the SITL's TCP port: pymavlink's
   UDP receive path never writes its logfile, its stream path does) replays in mavftc clean,
   with pymavlink's count of messages.
"""

import json
import os
import subprocess
import time
from collections import Counter
from pathlib import Path

import pytest

import support
from support import connect
from pymavlink import mavutil


def shared_dir() -> Path | None:
    base = Path(os.environ.get("MAVFTC_SHARED", support.REPO.parent / "shared"))
    d = base / "data" / "arduplane"
    return d if d.is_dir() else None


SHARED = shared_dir()
SHARED_LOGS = sorted(SHARED.glob("*.tlog")) if SHARED else []


def pymavlink_counts(path: Path, dialect: str = "ardupilotmega") -> Counter:
    m = mavutil.mavlink_connection(str(path), dialect=dialect)
    c: Counter = Counter()
    while True:
        msg = m.recv_msg()
        if msg is None:
            break
        if msg.get_type() in ("BAD_DATA", "UNKNOWN"):
            c[msg.get_type()] += 1
        else:
            c[msg.get_msgId()] += 1
    return c


def replay_json(mavftc_bin: Path, path: Path) -> dict:
    out = subprocess.run(
        [str(mavftc_bin), "replay", str(path), "--json"],
        capture_output=True, check=True, timeout=300,
    )
    print(out.stderr.decode().strip())
    return json.loads(out.stdout)


@pytest.mark.parametrize("log", SHARED_LOGS or [None], ids=lambda p: p.name if p else "absent")
def test_shared_tlog_counts_match_pymavlink(log, mavftc_bin):
    if log is None:
        pytest.skip("shared ArduPlane logs absent (set MAVFTC_SHARED)")
    ours = replay_json(mavftc_bin, log)["tlog"]
    theirs = pymavlink_counts(log)
    assert theirs.get("BAD_DATA", 0) == 0
    assert ours["bad_records"] == 0 and ours["skipped_bytes"] == 0, ours
    assert ours["truncated_tail_bytes"] == 0, ours
    ours_by_id = {int(k): v for k, v in ours["by_id"].items()}
    theirs_by_id = {k: v for k, v in theirs.items() if isinstance(k, int)}
    print(log.name, sum(ours_by_id.values()), "records,", len(ours_by_id), "ids;",
          "unknown to our dialect:", ours["unknown_ids"])
    assert ours_by_id == theirs_by_id


def test_pymavlink_reads_a_tlog_written_by_mavftc_run(dialect_dir, free_port, procs, mavftc_bin, tmp_path):
    port = free_port()
    tlog = tmp_path / "run.tlog"
    sitl = procs.start("sitl", [mavftc_bin, "sitl", "--listen", f"udpin:127.0.0.1:{port}",
                                "--seed", 7, "--duration", 6])
    comp = procs.start("companion", [mavftc_bin, "run", "--connect", f"udpout:127.0.0.1:{port}",
                                     "--tlog", tlog, "--summary-json", tmp_path / "run.json"])
    assert sitl.wait(60) == 0
    assert procs.stop(comp) == 0
    summary = json.loads((tmp_path / "run.json").read_text())
    c = pymavlink_counts(tlog, dialect="mavftc")
    assert c.get("BAD_DATA", 0) == 0 and c.get("UNKNOWN", 0) == 0, c
    total = sum(v for k, v in c.items() if isinstance(k, int))
    assert total == summary["tlog"]["records"], (total, summary["tlog"])
    assert c[105] > 100, "HIGHRES_IMU from the SITL"
    assert c[support.FTC_STATUS] > 10, "FTC_STATUS sent by the companion"
    ours = replay_json(mavftc_bin, tlog)
    assert ours["tlog"]["messages"] == total
    # Timestamps: UNIX µs of the run, never going back.
    m = mavutil.mavlink_connection(str(tlog), dialect="mavftc")
    last = 0.0
    now = time.time()
    while (msg := m.recv_msg()) is not None:
        t = msg._timestamp
        assert now - 600 < t <= now + 1 and t >= last
        last = t


def test_mavftc_replays_a_tlog_written_by_pymavlink(dialect_dir, free_port, procs, mavftc_bin, tmp_path):
    port = free_port()  # free for UDP; TCP on the same number is all but always free too
    tlog = tmp_path / "gcs.tlog"
    procs.start("sitl", [mavftc_bin, "sitl", "--listen", f"tcpin:127.0.0.1:{port}",
                         "--seed", 7, "--duration", 30])
    deadline = time.monotonic() + 10
    while True:
        try:
            conn = connect(f"tcp:127.0.0.1:{port}", "mavftc", 255, 190)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
    conn.setup_logfile(str(tlog))
    end = time.monotonic() + 4.0
    n = 0
    next_hb = 0.0
    while time.monotonic() < end:
        if time.monotonic() >= next_hb:
            conn.mav.heartbeat_send(6, 8, 0, 0, 4)
            next_hb = time.monotonic() + 0.5
        if conn.recv_match(blocking=True, timeout=0.05) is not None:
            n += 1
    conn.logfile.close()
    conn.close()
    assert n > 100
    ours = replay_json(mavftc_bin, tlog)
    t = ours["tlog"]
    assert t["bad_records"] == 0 and t["truncated_tail_bytes"] == 0, t
    assert t["messages"] + sum(t["unknown_ids"].values()) >= n, (t, n)
    assert ours["autopilot"] is not None, "the SITL was found in the pymavlink-written log"
