"""A pymavlink link to ArduPlane SITL for the test driver, paced by the vehicle's clock.

Inputs: a MAVLink URL (default the SITL's SERIAL0, `tcp:127.0.0.1:5760`). Outputs: the newest
vehicle time (`t_ms`, the autopilot's `time_boot_ms`, simulated time under `--speedup`), the
latest message of each type, the STATUSTEXT lines, and a tlog of every received message
(8-byte big-endian UNIX µs + frame, as pymavlink's `setup_logfile` writes).
Contracts: every wait is bounded twice, in vehicle time (`sim_s`) and in wall time (a SITL
that stalls must not hang CI); nothing here raises on a malformed or missing message field.
Units: ms of vehicle time, m, rad (ATTITUDE), degrees only where the name says `_deg`.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

# ArduPlane custom modes (ArduPlane `Mode::Number`).
MODES = {"MANUAL": 0, "CIRCLE": 1, "STABILIZE": 2, "FBWA": 5, "CRUISE": 7, "AUTO": 10,
         "RTL": 11, "LOITER": 12, "TAKEOFF": 13, "GUIDED": 15}
MODE_NAMES = {v: k for k, v in MODES.items()}

MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_MESSAGE = 512
ARMED_FLAG = 128  # MAV_MODE_FLAG_SAFETY_ARMED


class DriverError(RuntimeError):
    """The flight could not go on (a wait ran out, the vehicle stopped talking)."""


class Vehicle:
    """The autopilot as seen on one link."""

    def __init__(self, url: str, tlog: str | None, wall_factor_s: float = 3.0):
        # wall_factor_s: wall seconds allowed per simulated second of any wait (plus 30 s).
        self.m = mavutil.mavlink_connection(url, source_system=255, source_component=190,
                                            dialect="ardupilotmega", autoreconnect=False)
        if tlog:
            self.m.setup_logfile(tlog, mode="wb")
        self.wall_factor_s = wall_factor_s
        self.t_ms = 0
        self.last: dict[str, object] = {}
        self.texts: list[tuple[int, str]] = []
        self.acks: list[tuple[int, int, int]] = []  # (t_ms, command, result)
        self.params: dict[str, tuple[float, int]] = {}  # name -> (value, t_ms of echo)
        self.heartbeat = None
        self.listeners: list = []  # callables msg -> None, called for every message

    # --- receiving -------------------------------------------------------------------
    def pump(self, timeout_s: float = 0.05) -> None:
        """Read what has arrived (at least one wait of timeout_s), update the state."""
        msg = self.m.recv_match(blocking=True, timeout=timeout_s)
        while msg is not None:
            self._on(msg)
            msg = self.m.recv_match(blocking=False)

    def _on(self, msg) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        # Only the autopilot's own clock (the companion's forwarded messages carry its own).
        t = getattr(msg, "time_boot_ms", None) if msg.get_srcComponent() == 1 else None
        if isinstance(t, int) and t > self.t_ms:
            self.t_ms = t
        self.last[kind] = msg
        if kind == "HEARTBEAT" and msg.get_srcComponent() == 1 and msg.type != 6:
            self.heartbeat = msg
        elif kind == "STATUSTEXT":
            self.texts.append((self.t_ms, str(msg.text)))
        elif kind == "COMMAND_ACK":
            self.acks.append((self.t_ms, msg.command, msg.result))
        elif kind == "PARAM_VALUE":
            name = str(msg.param_id).rstrip("\x00")
            self.params[name] = (float(msg.param_value), self.t_ms)
        for f in self.listeners:
            f(msg)

    def wait(self, pred, sim_s: float, what: str):
        """Pump until pred() is truthy; DriverError after sim_s of vehicle time (or the wall
        bound). Returns pred()'s value."""
        t0, w0 = self.t_ms, time.monotonic()
        wall = 30.0 + sim_s * self.wall_factor_s
        while True:
            v = pred()
            if v:
                return v
            if self.t_ms - t0 > sim_s * 1000 or time.monotonic() - w0 > wall:
                raise DriverError(f"timed out waiting for {what} (t = {self.t_ms} ms)")
            self.pump()

    def sleep_until(self, t_ms: int) -> None:
        """Pump until the vehicle clock reaches t_ms."""
        self.wait(lambda: self.t_ms >= t_ms, (t_ms - self.t_ms) / 1000 + 5, f"t = {t_ms} ms")

    # --- state -------------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        return bool(self.heartbeat and self.heartbeat.base_mode & ARMED_FLAG)

    @property
    def mode(self) -> str:
        if not self.heartbeat:
            return "?"
        return MODE_NAMES.get(self.heartbeat.custom_mode, str(self.heartbeat.custom_mode))

    def rel_alt_m(self) -> float | None:
        g = self.last.get("GLOBAL_POSITION_INT")
        return g.relative_alt / 1000.0 if g is not None else None

    # --- sending -----------------------------------------------------------------------
    def command(self, cmd: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.m.mav.command_long_send(self.m.target_system, 1, cmd, 0, *p)

    def command_acked(self, cmd: int, *params: float, sim_s: float = 3.0) -> int | None:
        """Send a COMMAND_LONG and return its COMMAND_ACK result (None: no ack in sim_s)."""
        n = len(self.acks)
        self.command(cmd, *params)
        try:
            return self.wait(lambda: next((a[2] + 1 for a in self.acks[n:] if a[1] == cmd),
                                          None), sim_s, f"ack of command {cmd}") - 1
        except DriverError:
            return None

    def set_param(self, name: str, value: float, tries: int = 4) -> tuple[int, int]:
        """PARAM_SET until its PARAM_VALUE echo arrives. Returns (sent_t_ms, echo_t_ms) of
        the attempt that was echoed."""
        for _ in range(tries):
            self.params.pop(name, None)
            sent = self.t_ms
            self.m.mav.param_set_send(self.m.target_system, 1, name.encode(), float(value),
                                      mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
            try:
                self.wait(lambda: name in self.params, 2.0, f"echo of {name}")
            except DriverError:
                continue
            got = self.params[name][0]
            if abs(got - value) > 1e-4 * max(1.0, abs(value)):
                raise DriverError(f"{name} echoed {got}, not {value}")
            return sent, self.params[name][1]
        raise DriverError(f"no echo of PARAM_SET {name}")

    def get_param(self, name: str) -> float | None:
        self.params.pop(name, None)
        self.m.mav.param_request_read_send(self.m.target_system, 1, name.encode(), -1)
        try:
            self.wait(lambda: name in self.params, 3.0, f"value of {name}")
        except DriverError:
            return None
        return self.params[name][0]

    def set_mode(self, mode: str) -> int | None:
        return self.command_acked(MAV_CMD_DO_SET_MODE, 1, MODES[mode])

    def request_stream(self, msg_id: int, hz: float) -> int | None:
        return self.command_acked(MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)

    def close(self) -> None:
        try:
            if self.m.logfile:
                self.m.logfile.close()
            self.m.close()
        except OSError:
            pass
