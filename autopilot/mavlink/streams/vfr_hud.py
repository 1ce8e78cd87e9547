"""VFR_HUD (74): ground speed, heading, throttle %, AMSL altitude, climb rate."""

import math

from autopilot.common.mavlink_dialect import common as m
from autopilot.common.rotations import yaw_from_quat
from autopilot.mavlink.streams.stream import Stream


def send(mav, t) -> bool:
    v = t.velocity
    speed = math.hypot(v[0], v[1])
    heading = round(math.degrees(yaw_from_quat(t.q))) % 360
    throttle = round(100.0 * max(0.0, min(1.0, t.thrust_normalized)))
    mav.vfr_hud_send(speed, speed, heading, throttle, t.home.alt - t.position[2], -v[2])
    return True


STREAM = Stream("VFR_HUD", m.MAVLINK_MSG_ID_VFR_HUD, 4.0, 10.0, send)
