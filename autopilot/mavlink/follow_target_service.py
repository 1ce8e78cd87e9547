"""Follow-target microservice: FOLLOW_TARGET (144) from the ground station is the target of AUTO.FOLLOW_TARGET
(PX4 mavlink_receiver.cpp handle_message_follow_target → follow_target → TargetEstimator).

Each message with a position (est_capabilities bit 0) becomes a target measurement in the local NED frame: lat/lon
degE7, alt m AMSL, vel[] NED m/s when bit 1 is set. A message without a position, or with an impossible one, is
refused with a STATUSTEXT (once until a good one arrives) and not used. After 3 s (wall, on arrival; PX4's
TargetEstimator GPS_MESSAGE_STALE_TIMEOUT_MS) without a good message the target is lost: in FOLLOW_TARGET the
vehicle holds where it is, as PX4 does, and says so.
"""

from __future__ import annotations

import math
from typing import Any

from autopilot.common.geo import GeoPoint, geodetic_to_ned
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import Mode
from autopilot.control.follow import TARGET_TIMEOUT
from autopilot.mavlink.port import Handler, Port, Sender, Service

CAP_POS, CAP_VEL = 1, 2  # FOLLOW_TARGET est_capabilities bits


class FollowTargetService(Service):
    def __init__(self, port: Port) -> None:
        self.port = port
        self.last_wall: float | None = None  # arrival (wall) of the last good FOLLOW_TARGET
        self._refused = False  # a refusal was said since the last good message

    def handlers(self) -> dict[str, Handler]:
        return {"FOLLOW_TARGET": self._on_follow_target}

    def _on_follow_target(self, link: Sender, msg: Any) -> None:
        lat, lon, alt = msg.lat * 1e-7, msg.lon * 1e-7, msg.alt
        why = ""
        if not msg.est_capabilities & CAP_POS:
            why = "follow target: message without a position"
        elif not (-90 <= lat <= 90 and -180 <= lon <= 180 and math.isfinite(alt)):
            why = "follow target: invalid position"
        vel = None
        if not why and msg.est_capabilities & CAP_VEL:
            vel = (float(msg.vel[0]), float(msg.vel[1]), float(msg.vel[2]))
            if not all(math.isfinite(x) and abs(x) < 100.0 for x in vel):
                why = "follow target: invalid velocity"
        if why:
            if not self._refused:
                self._refused = True
                self.port.statustext(why, m.MAV_SEVERITY_WARNING)
            return
        self._refused = False
        v = self.port.vehicle
        pos = geodetic_to_ned(v.home, GeoPoint(lat, lon, alt))
        if self.last_wall is None:
            self.port.statustext("follow target: target received", m.MAV_SEVERITY_INFO)
        self.last_wall = self.port.now()
        v.follow_target(pos, vel)

    def poll(self, now: float) -> None:
        if self.last_wall is not None and now - self.last_wall > TARGET_TIMEOUT:
            self.last_wall = None
            v = self.port.vehicle
            v.follow_target(None, None)
            if v.mode is Mode.FOLLOW_TARGET:
                self.port.statustext(f"follow target lost for {TARGET_TIMEOUT:g} s: holding", m.MAV_SEVERITY_WARNING)
