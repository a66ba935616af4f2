"""Landing ArduPlane SITL by an AUTO mission (fixed-wing ArduPlane has no QLAND).

Input: a `Vehicle` in flight near home. Output: a dict for the truth file
(`landing_mission`, `landing_started_time_boot_ms`, `landed_time_boot_ms` (at rest on the ground), `disarmed_time_boot_ms`).
The mission: two approach waypoints on the runway's extended centre line (runway heading
353 deg at the SITL's home, so the approach comes from the south), then NAV_LAND at home;
ArduPlane flares at LAND_FLARE_ALT and disarms LAND_DISARMDELAY s after touch-down.
Contracts: landed = first GLOBAL_POSITION_INT with relative altitude < 1.5 m and ground
speed < 3 m/s after the mission started; every wait bounded in vehicle time. Units: m, m/s.
"""

from __future__ import annotations

import math

from pymavlink import mavutil

from vehicle import DriverError

HOME = (-35.363261, 149.165230)
RUNWAY_DEG = 353.0
# (distance before the threshold along the approach m, relative altitude m); then LAND at home.
APPROACH = [(900.0, 50.0), (450.0, 25.0)]
EARTH_R_M = 6_371_000.0


def offset(lat: float, lon: float, bearing_deg: float, dist_m: float) -> tuple[float, float]:
    """Point dist_m from (lat, lon) along bearing_deg (flat-earth, fine for 2 km)."""
    b = math.radians(bearing_deg)
    dlat = dist_m * math.cos(b) / EARTH_R_M
    dlon = dist_m * math.sin(b) / (EARTH_R_M * math.cos(math.radians(lat)))
    return lat + math.degrees(dlat), lon + math.degrees(dlon)


def mission_items():
    """(command, lat, lon, rel alt m) of the landing mission, seq 0 = home placeholder."""
    back = (RUNWAY_DEG + 180.0) % 360.0
    items = [(mavutil.mavlink.MAV_CMD_NAV_WAYPOINT, *HOME, 0.0)]
    for dist, alt in APPROACH:
        items.append((mavutil.mavlink.MAV_CMD_NAV_WAYPOINT, *offset(*HOME, back, dist), alt))
    items.append((mavutil.mavlink.MAV_CMD_NAV_LAND, *HOME, 0.0))
    return items


def upload(v, items) -> None:
    """The mission protocol: MISSION_COUNT, answer each MISSION_REQUEST(_INT), MISSION_ACK."""
    reqs: list[int] = []
    acks: list[int] = []

    def on(msg):
        if msg.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            reqs.append(msg.seq)
        elif msg.get_type() == "MISSION_ACK":
            acks.append(msg.type)

    v.listeners.append(on)
    try:
        v.m.mav.mission_count_send(v.m.target_system, 1, len(items), 0)
        while not acks:
            v.wait(lambda: reqs or acks, 5, "a mission request")
            while reqs:
                seq = reqs.pop(0)
                cmd, lat, lon, alt = items[seq]
                v.m.mav.mission_item_int_send(
                    v.m.target_system, 1, seq, mavutil.mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                    cmd, 0, 1, 0, 0, 0, 0, int(lat * 1e7), int(lon * 1e7), alt, 0)
    finally:
        v.listeners.remove(on)
    if acks[0] != 0:
        raise DriverError(f"mission refused (MISSION_ACK type {acks[0]})")


def land(v, set_mode, log) -> dict:
    items = mission_items()
    upload(v, items)
    v.m.mav.mission_set_current_send(v.m.target_system, 1, 1)
    start = v.t_ms
    set_mode("AUTO")

    def touched():
        g = v.last.get("GLOBAL_POSITION_INT")
        if g is None or g.time_boot_ms <= start:
            return None
        speed = math.hypot(g.vx, g.vy) / 100.0
        return g.time_boot_ms if g.relative_alt < 1500 and speed < 3.0 else None

    out = {"landing_mission": [{"cmd": c, "lat": la, "lon": lo, "rel_alt_m": al}
                               for c, la, lo, al in items[1:]],
           "landing_started_time_boot_ms": start}
    out["landed_time_boot_ms"] = v.wait(touched, 300, "landed (at rest)")
    log(f"landed at {out['landed_time_boot_ms']} ms")
    v.wait(lambda: not v.armed, 60, "the disarm after landing")
    out["disarmed_time_boot_ms"] = v.t_ms
    log("disarmed")
    return out
