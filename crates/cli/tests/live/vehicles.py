"""Simulated MAVLink vehicles for `regroup live`'s tests and benchmark, written with pymavlink
(the reference Python implementation: an independent peer for the bridge's Rust MAVLink).

Each vehicle has its own system id (component 1, the autopilot) and its own UDP socket, sending
to the bridge's `udpin` port (pymavlink `udpout`), so the bridge learns one address per vehicle.
It sends HEARTBEAT at 1 Hz (MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_GENERIC, MAV_STATE_ACTIVE) and
LOCAL_POSITION_NED at 10 Hz, and tracks the last SET_POSITION_TARGET_LOCAL_NED addressed to it
(position and velocity feed-forward) with a simple model: a PD law on position and velocity,
acceleration bounded by A_MAX and speed by V_MAX, integrated at 50 Hz. A vehicle that is
silenced stops sending anything (it has failed, as far as the bridge can tell).

With `geodetic=(lat0, lon0, alt0)` (the scenario's origin), a vehicle also reports
GLOBAL_POSITION_INT and follows SET_POSITION_TARGET_GLOBAL_INT, converting with the local tangent
plane at the origin (WGS-84's equatorial radius, equirectangular); its LOCAL_POSITION_NED is then
in a frame of its own (offset by `local_offset`, as each real vehicle's EKF origin is its own
take-off point), which the bridge must not use.
"""
import math
import time

from pymavlink import mavutil

V_MAX = 5.0  # m/s
A_MAX = 4.0  # m/s^2
KP = 2.0  # 1/s^2
KD = 2.8  # 1/s
PHYSICS_HZ = 50.0
POSITION_HZ = 10.0


EARTH_RADIUS_M = 6378137.0


def to_global(geodetic, ned):
    lat0, lon0, alt0 = geodetic
    north = EARTH_RADIUS_M * math.pi / 180.0
    east = north * math.cos(math.radians(lat0))
    return (round((lat0 + ned[0] / north) * 1e7), round((lon0 + ned[1] / east) * 1e7),
            round((alt0 - ned[2]) * 1000))


def to_ned(geodetic, lat_e7, lon_e7, alt_m):
    lat0, lon0, alt0 = geodetic
    north = EARTH_RADIUS_M * math.pi / 180.0
    east = north * math.cos(math.radians(lat0))
    return [(lat_e7 * 1e-7 - lat0) * north, (lon_e7 * 1e-7 - lon0) * east, -(alt_m - alt0)]


class Vehicle:
    def __init__(self, system_id, ned, bridge, geodetic=None, local_offset=(0.0, 0.0, 0.0)):
        self.geodetic = geodetic
        self.local_offset = list(local_offset)
        self.system_id = system_id
        self.p = list(ned)
        self.v = [0.0, 0.0, 0.0]
        self.target_p = list(ned)
        self.target_v = [0.0, 0.0, 0.0]
        self.silenced = False
        self.silenced_at = None
        self.setpoints = []  # receive times of setpoints addressed to us
        self.stamps = []  # their time_boot_ms, s: when the bridge sent them, on its clock
        self.foreign = 0  # setpoints addressed to another system id
        self.wrong_frame = 0  # setpoints of the other frame's message
        self.other = 0  # other messages received
        self.conn = mavutil.mavlink_connection(
            f"udpout:{bridge}", source_system=system_id, source_component=1, dialect="common"
        )
        self.next_heartbeat = 0.0
        self.next_position = 0.0

    def silence(self, now):
        self.silenced = True
        self.silenced_at = now

    def receive(self, now):
        while True:
            try:
                msg = self.conn.recv_msg()
            except (ConnectionRefusedError, OSError):
                return
            if msg is None:
                return
            kind = msg.get_type()
            if kind in ("SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT"):
                if msg.target_system != self.system_id:
                    self.foreign += 1
                    continue
                if self.silenced:
                    continue
                if (kind == "SET_POSITION_TARGET_GLOBAL_INT") != (self.geodetic is not None):
                    self.wrong_frame += 1
                    continue
                self.setpoints.append(now)
                self.stamps.append(msg.time_boot_ms / 1000.0)
                if self.geodetic is None:
                    self.target_p = [msg.x, msg.y, msg.z]
                else:
                    self.target_p = to_ned(self.geodetic, msg.lat_int, msg.lon_int, msg.alt)
                self.target_v = [msg.vx, msg.vy, msg.vz]
            elif kind != "BAD_DATA":
                self.other += 1

    def send(self, now, boot):
        if self.silenced:
            return
        ms = int((now - boot) * 1000) & 0xFFFFFFFF
        try:
            if now >= self.next_heartbeat:
                self.conn.mav.heartbeat_send(
                    mavutil.mavlink.MAV_TYPE_QUADROTOR,
                    mavutil.mavlink.MAV_AUTOPILOT_GENERIC,
                    0, 0, mavutil.mavlink.MAV_STATE_ACTIVE,
                )
                self.next_heartbeat = max(self.next_heartbeat + 1.0, now)
            if now >= self.next_position:
                local = [p - o for p, o in zip(self.p, self.local_offset)]
                self.conn.mav.local_position_ned_send(ms, *local, *self.v)
                if self.geodetic is not None:
                    lat, lon, alt = to_global(self.geodetic, self.p)
                    v = [round(x * 100) for x in self.v]
                    self.conn.mav.global_position_int_send(ms, lat, lon, alt, 0, *v, 0)
                self.next_position = max(self.next_position + 1.0 / POSITION_HZ, now)
        except OSError:
            pass

    def step(self, dt):
        if self.silenced:
            return
        a = [KP * (tp - p) + KD * (tv - v)
             for p, v, tp, tv in zip(self.p, self.v, self.target_p, self.target_v)]
        norm = math.sqrt(sum(x * x for x in a))
        if norm > A_MAX:
            a = [x * A_MAX / norm for x in a]
        self.v = [v + x * dt for v, x in zip(self.v, a)]
        speed = math.sqrt(sum(x * x for x in self.v))
        if speed > V_MAX:
            self.v = [x * V_MAX / speed for x in self.v]
        self.p = [p + v * dt for p, v in zip(self.p, self.v)]


class Swarm:
    """Vehicles with system ids 1..n at `starts` (NED), talking to the bridge at `bridge`."""

    def __init__(self, starts, bridge, system_ids=None, track_separation=True, geodetic=None):
        ids = system_ids or list(range(1, len(starts) + 1))
        self.track_separation = track_separation
        # With an origin, each vehicle's local frame is its own (offset by its start).
        self.vehicles = [Vehicle(i, p, bridge, geodetic,
                                 p if geodetic is not None else (0.0, 0.0, 0.0))
                         for i, p in zip(ids, starts)]
        self.boot = time.monotonic()
        self.closest = math.inf  # closest approach of two live vehicles, m
        self.next_physics = self.boot

    def run_for(self, seconds, on_tick=None):
        """Runs the vehicles for `seconds` of wall-clock time; `on_tick(now)` every physics step."""
        end = time.monotonic() + seconds
        dt = 1.0 / PHYSICS_HZ
        while True:
            now = time.monotonic()
            if now >= end:
                return
            for v in self.vehicles:
                v.receive(now)
            if now >= self.next_physics:
                for v in self.vehicles:
                    v.step(dt)
                self.next_physics += dt
                if now - self.next_physics > 0.5:
                    self.next_physics = now  # fell behind: do not try to catch up
                if self.track_separation:
                    self.closest = min(self.closest, self.min_separation())
                if on_tick:
                    on_tick(now)
            for v in self.vehicles:
                v.send(now, self.boot)
            time.sleep(0.001)

    def min_separation(self):
        live = [v.p for v in self.vehicles if not v.silenced]
        best = math.inf
        for i in range(len(live)):
            for j in range(i + 1, len(live)):
                best = min(best, math.dist(live[i], live[j]))
        return best
