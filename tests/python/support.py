"""Helpers shared by the Python interop tests (imported by conftest.py and the tests).

Everything here talks to 127.0.0.1 only, and every wait is bounded.
MAVLINK20 must be set before pymavlink is imported: conftest.py does it first.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import sysconfig
import time
from pathlib import Path
from typing import Callable, Iterable

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402
from pymavlink.generator import mavcrc  # noqa: E402

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
DIALECT_XML = REPO / "dialect" / "mavftc.xml"
# Launcher that runs a pymavlink/MAVProxy script with our generated dialect importable.
WITH_DIALECT = HERE / "with_dialect.py"
SCRIPTS = Path(sysconfig.get_path("scripts"))

# Our ids (dialect/mavftc.xml).
FTC_STATUS = 43000
FTC_ACTUATOR_HEALTH = 43001
FTC_SENSOR_HEALTH = 43002
FTC_CONTROL = 43003
FTC_FAULT_TRUTH = 43004
FTC_IDS = (FTC_STATUS, FTC_ACTUATOR_HEALTH, FTC_SENSOR_HEALTH, FTC_CONTROL)
FTC_NAMES = ("FTC_STATUS", "FTC_ACTUATOR_HEALTH", "FTC_SENSOR_HEALTH", "FTC_CONTROL")
NAMED_VALUES = {"FTC_STATE", "FTC_RES", "FTC_THR", "FTC_FP", "FTC_FQ", "FTC_FR"}
MAV_CMD_FTC_INJECT_FAULT = 44000
MAV_CMD_FTC_CLEAR_FAULTS = 44001
MAV_CMD_INJECT_FAILURE = 420
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_DENIED = 2
COMPANION_COMP = 191
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8


def script(name: str) -> Path:
    """A console script of the venv running the tests (mavgen.py, mavproxy.py, ...)."""
    p = SCRIPTS / name
    if not p.exists():
        p = Path(sys.executable).parent / name
    return p


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago (bind port 0, read, close)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def generate_dialect(out_dir: Path) -> Path:
    """mavgen our XML into out_dir/mavftc.py (MAVLink 2: wire protocol 1.0 drops ids > 255)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / "mavftc.py"
    r = subprocess.run(
        [
            sys.executable,
            str(script("mavgen.py")),
            "--lang=Python3",
            "--wire-protocol=2.0",
            f"--output={out}",
            str(DIALECT_XML),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "MAVLINK20": "1"},
    )
    if r.returncode != 0 or not out.exists():
        raise RuntimeError(f"mavgen failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return out


def register_dialect_dir(d: Path) -> None:
    import pymavlink.dialects.v20 as v20

    if str(d) not in v20.__path__:
        v20.__path__.append(str(d))


def connect(url: str, dialect: str, source_system: int, source_component: int):
    """A pymavlink connection bound to one dialect module (pymavlink's dialect is global
    state: each connection keeps the module that was current when it was made)."""
    conn = mavutil.mavlink_connection(
        url,
        dialect=dialect,
        source_system=source_system,
        source_component=source_component,
        autoreconnect=False,
    )
    mod = type(conn.mav).__module__
    assert mod == f"pymavlink.dialects.v20.{dialect}", mod
    return conn


def raw_v2_frame(
    msg_id: int,
    payload: bytes,
    sysid: int,
    compid: int,
    seq: int = 0,
    crc_extra: int = 0,
) -> bytes:
    """A MAVLink 2 frame built by hand (for ids no dialect defines)."""
    hdr = bytes(
        [
            0xFD,
            len(payload),
            0,
            0,
            seq & 0xFF,
            sysid,
            compid,
            msg_id & 0xFF,
            (msg_id >> 8) & 0xFF,
            (msg_id >> 16) & 0xFF,
        ]
    )
    crc = mavcrc.x25crc(hdr[1:] + payload)
    crc.accumulate(bytes([crc_extra]))
    return hdr + payload + crc.crc.to_bytes(2, "little")



def is_nan(x: float) -> bool:
    return isinstance(x, float) and math.isnan(x)


def f32(x: float) -> float:
    """x rounded to float32, as it travels on the wire."""
    import struct

    return struct.unpack("<f", struct.pack("<f", x))[0]


class Collector:
    """Reads a pymavlink connection and keeps every message, in order."""

    def __init__(self, conn):
        self.conn = conn
        self.msgs: list = []
        self.on_msg: Callable | None = None

    def drain(self, timeout: float = 0.0) -> int:
        """Read what is there; wait at most `timeout` for the first message."""
        n = 0
        deadline = time.monotonic() + timeout
        while True:
            m = self.conn.recv_msg()
            if m is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return n
                self.conn.select(min(left, 0.02))
                continue
            self.msgs.append(m)
            n += 1
            if self.on_msg is not None:
                self.on_msg(m)
            deadline = 0  # got one: only take what is already buffered

    def wait_for(self, pred: Callable, timeout: float, what: str = "message", tick=None, since=None):
        """The first message with pred(m) true, among those received from index `since`
        on (default: from now); fails after `timeout` seconds."""
        deadline = time.monotonic() + timeout
        start = len(self.msgs) if since is None else since
        for m in self.msgs[start:]:
            if pred(m):
                return m
        start = len(self.msgs)
        while time.monotonic() < deadline:
            if tick is not None:
                tick()
            self.drain(0.05)
            for m in self.msgs[start:]:
                if pred(m):
                    return m
            start = len(self.msgs)
        types = sorted({m.get_type() for m in self.msgs[-500:]})
        raise AssertionError(f"no {what} within {timeout} s; recent types: {types}")

    def of(self, type_name: str, src_comp: int | None = None) -> list:
        return [
            m
            for m in self.msgs
            if m.get_type() == type_name
            and (src_comp is None or m.get_srcComponent() == src_comp)
        ]


class Proc:
    def __init__(self, name: str, popen: subprocess.Popen, log: Path):
        self.name = name
        self.popen = popen
        self.log_path = log

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self):
        return self.popen.poll()

    def wait(self, timeout: float) -> int:
        return self.popen.wait(timeout=timeout)

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def tail(self, n: int = 40) -> str:
        return "\n".join(self.log().splitlines()[-n:])


class Processes:
    """Starts subprocesses (each in its own session, output to a log file) and ends them,
    by their own process group id, in teardown."""

    def __init__(self, log_dir: Path):
        self.log_dir = log_dir
        self.procs: list[Proc] = []

    def start(
        self,
        name: str,
        argv: Iterable,
        cwd: Path | None = None,
        env: dict | None = None,
    ) -> Proc:
        log = self.log_dir / f"{name}.log"
        fh = open(log, "wb")
        p = subprocess.Popen(
            [str(a) for a in argv],
            stdin=subprocess.DEVNULL,
            stdout=fh,
            stderr=subprocess.STDOUT,
            cwd=str(cwd) if cwd else None,
            env={**os.environ, "MAVLINK20": "1", **(env or {})},
            start_new_session=True,
        )
        fh.close()
        proc = Proc(name, p, log)
        self.procs.append(proc)
        return proc

    def stop(self, proc: Proc, sig=signal.SIGINT, grace: float = 5.0) -> int:
        """SIGINT (our binaries then write their summary), then SIGKILL after `grace` s."""
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                return proc.wait(grace)
            except subprocess.TimeoutExpired:
                pass
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(5)
        return proc.popen.returncode

    def stop_all(self) -> None:
        for p in reversed(self.procs):
            self.stop(p, grace=3.0)
        for p in self.procs:
            # Shown by pytest for a failing test (captured teardown output).
            print(f"----- {p.name} (pid {p.pid}, rc {p.popen.returncode}) log tail -----")
            print(p.tail(30))


def read_json(path: Path) -> dict:
    with open(path) as f:
        return json.load(f)
