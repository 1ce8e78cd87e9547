"""Offboard microservice: SET_ATTITUDE_TARGET and SET_POSITION_TARGET_LOCAL_NED (PX4 semantics,
docs/px4-compatibility.md §3).

A valid setpoint becomes the commander's offboard target; the stream must already flow before OFFBOARD is
accepted. The service reports the wall time since the last valid setpoint; the vehicle's failsafe drops the target
and falls back to HOLD after COM_OF_LOSS_T of it (autopilot/failsafe.py). Invalid
setpoints (NaN in a used field, a zero or far-from-unit quaternion, thrust outside [0, 1], unsupported masks or
frames) are refused with a STATUSTEXT and do not count as a live stream; a nearly-unit quaternion is normalised.

SET_POSITION_TARGET_LOCAL_NED frames, as PX4's mavlink_receiver.cpp takes them: LOCAL_NED, and BODY_NED for velocity
(rotated by the vehicle's yaw when the commander first uses the target; PX4 drops a BODY_NED position, so it is
refused here). LOCAL_OFFSET_NED and BODY_OFFSET_NED (which PX4 refuses) are taken with their MAVLink meaning:
position relative to the vehicle's position on arrival, BODY_OFFSET_NED rotated by the yaw. A yaw rate (bit 2048
clear) with the yaw ignored turns the vehicle at that rate; with a yaw as well it must be 0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial
from typing import Any

from autopilot.commander import OffboardTarget
from autopilot.common.mavlink_dialect import common as m
from autopilot.failsafe import Link
from autopilot.mavlink.port import Handler, Port, Sender, Service

IGNORE_ROLL_RATE, IGNORE_PITCH_RATE, IGNORE_YAW_RATE, IGNORE_THRUST, IGNORE_ATTITUDE = 1, 2, 4, 64, 128
POS_IGNORE = 0b111  # x, y, z
VEL_IGNORE = 0b111 << 3
ACC_IGNORE = 0b111 << 6
YAW_IGNORE = 1 << 10
YAW_RATE_IGNORE = 1 << 11
MAX_YAW_RATE = 20.0  # rad/s, as for SET_ATTITUDE_TARGET's body rates
# frame → (rotated by the yaw, position relative to the vehicle's); docs/px4-compatibility.md §3.2
FRAMES = {
    m.MAV_FRAME_LOCAL_NED: (False, False),
    m.MAV_FRAME_BODY_NED: (True, False),
    m.MAV_FRAME_LOCAL_OFFSET_NED: (False, True),
    m.MAV_FRAME_BODY_OFFSET_NED: (True, True),
}


class RefusedError(ValueError):
    pass


def _finite(*xs: float) -> bool:
    return all(math.isfinite(x) for x in xs)


def attitude_target(msg) -> OffboardTarget:
    mask = msg.type_mask
    att = None
    if not mask & IGNORE_ATTITUDE:
        q = tuple(msg.q)
        n = math.sqrt(sum(c * c for c in q)) if _finite(*q) else math.nan
        if not 0.5 <= n <= 1.5:
            raise RefusedError("attitude target: zero, non-unit or NaN quaternion")
        att = tuple(c / n for c in q)
    rates = [msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate]
    for i, bit in enumerate((IGNORE_ROLL_RATE, IGNORE_PITCH_RATE, IGNORE_YAW_RATE)):
        if mask & bit:
            rates[i] = 0.0
        elif not math.isfinite(rates[i]) or abs(rates[i]) > 20.0:
            raise RefusedError("attitude target: body rate NaN or beyond 20 rad/s")
    thrust = None
    if not mask & IGNORE_THRUST:
        if not (math.isfinite(msg.thrust) and 0.0 <= msg.thrust <= 1.0):
            raise RefusedError("attitude target: thrust must be in [0, 1]")
        thrust = msg.thrust
    if att is None and thrust is None and rates == [0.0, 0.0, 0.0] and mask & 7 == 7:
        raise RefusedError("attitude target: every field ignored")
    return OffboardTarget(attitude=att, rates=(rates[0], rates[1], rates[2]), thrust=thrust)


def _triple(mask: int, ignore: int, values: tuple[float, float, float], what: str, names: str):
    """The three values when the mask uses them, None when it ignores all three; refused otherwise."""
    if mask & ignore == ignore:
        return None
    if mask & ignore:
        raise RefusedError(f"position target: give all of {names} or none")
    if not _finite(*values):
        raise RefusedError(f"position target: NaN {what}")
    return values


def position_target(msg) -> OffboardTarget:
    frame = msg.coordinate_frame
    if frame not in FRAMES:
        raise RefusedError(f"position target: frame {frame} unsupported")
    body, offset = FRAMES[frame]
    mask = msg.type_mask
    if mask & ACC_IGNORE != ACC_IGNORE:
        raise RefusedError("position target: acceleration setpoints unsupported")
    pos = _triple(mask, POS_IGNORE, (msg.x, msg.y, msg.z), "position", "x, y, z")
    vel = _triple(mask, VEL_IGNORE, (msg.vx, msg.vy, msg.vz), "velocity", "vx, vy, vz") or (0.0, 0.0, 0.0)
    if pos is None and mask & VEL_IGNORE:
        raise RefusedError("position target: neither position nor velocity")
    if pos is not None and frame == m.MAV_FRAME_BODY_NED:  # PX4 drops it; BODY_OFFSET_NED is the body offset
        raise RefusedError("position target: frame 8 takes no position")
    yaw = None
    if not mask & YAW_IGNORE:
        if not math.isfinite(msg.yaw):
            raise RefusedError("position target: NaN yaw")
        yaw = msg.yaw
    yaw_rate = None
    if not mask & YAW_RATE_IGNORE:
        if not (math.isfinite(msg.yaw_rate) and abs(msg.yaw_rate) <= MAX_YAW_RATE):
            raise RefusedError("position target: yaw rate NaN or beyond 20 rad/s")
        if yaw is not None and msg.yaw_rate != 0.0:  # no yaw-rate feed-forward on the position loop's yaw
            raise RefusedError("position target: yaw and a yaw rate together")
        yaw_rate = None if yaw is not None else msg.yaw_rate
    return OffboardTarget(position=pos, velocity=vel, yaw=yaw, yaw_rate=yaw_rate, body=body, offset=offset)


class OffboardService(Service):
    def __init__(self, port: Port) -> None:
        self.port = port
        self.last_wall: float | None = None
        self.refused = 0

    def handlers(self) -> dict[str, Handler]:
        return {
            "SET_ATTITUDE_TARGET": partial(self._on_target, attitude_target),
            "SET_POSITION_TARGET_LOCAL_NED": partial(self._on_target, position_target),
        }

    def _on_target(self, decode: Callable[[Any], OffboardTarget], link: Sender, msg: Any) -> None:
        try:
            target = decode(msg)
        except RefusedError as exc:
            self.refused += 1
            if self.refused == 1 or self.refused % 50 == 0:  # say why, without flooding at 20 Hz
                self.port.statustext(str(exc)[:50], m.MAV_SEVERITY_WARNING)
            return
        self.port.vehicle.set_offboard(target)
        self.last_wall = self.port.now()

    def poll(self, now: float) -> None:
        self.port.vehicle.report_link(Link.OFFBOARD, None if self.last_wall is None else now - self.last_wall)
