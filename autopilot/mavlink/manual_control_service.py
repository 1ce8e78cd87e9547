"""Manual control microservice: MANUAL_CONTROL (69) from a joystick ground station (QGC's virtual joystick,
MAVSDK's manual_control plugin), as PX4's mavlink_receiver.cpp handle_message_manual_control takes it
(docs/px4-compatibility.md §10).

Scaling is PX4's: x (pitch), y (roll) and r (yaw) in [-1000, 1000] divided by 1000; z in [0, 1000] mapped to a
zero-centred throttle z / 500 − 1, so 500 is the centre (hold altitude). Only a message whose ``target`` is this
vehicle (or 0, broadcast) is taken. An axis outside its range, INT16_MAX ("axis unused" in MAVLink, which PX4
would read as a full deflection) or a non-finite value is refused: a STATUSTEXT says why once per run of bad
messages, and the vehicle keeps the last good input, so the loss failsafe (COM_RC_LOSS_T, in the commander on
simulated time) still runs if no good input follows. Buttons and the extension axes are not used (PX4 maps them
to switches only with RC_MAP_* settings).
"""

from __future__ import annotations

import math
from typing import Any

from autopilot.common.mavlink_dialect import common as m
from autopilot.control.sticks import Sticks
from autopilot.mavlink.port import Handler, Port, Sender, Service

AXIS_MAX = 1000  # x, y, r in [-1000, 1000]; z in [0, 1000]


class RefusedError(ValueError):
    pass


def sticks_from(msg: Any) -> Sticks:
    """PX4's manual_control_setpoint from one MANUAL_CONTROL message; RefusedError for out-of-range axes."""
    values = {"x": msg.x, "y": msg.y, "z": msg.z, "r": msg.r}
    for name, v in values.items():
        if not math.isfinite(float(v)):
            raise RefusedError(f"manual control: {name} not finite")
        lo = 0 if name == "z" else -AXIS_MAX
        if not lo <= v <= AXIS_MAX:
            raise RefusedError(f"manual control: {name}={v:g} outside [{lo}, {AXIS_MAX}]")
    return Sticks(msg.x / 1000.0, msg.y / 1000.0, msg.z / 500.0 - 1.0, msg.r / 1000.0)


class ManualControlService(Service):
    def __init__(self, port: Port) -> None:
        self.port = port
        self.latest: Sticks | None = None  # the newest input taken
        self.last_wall: float | None = None  # and when it arrived (wall; the loss timer is on simulated time)
        self.refused = 0
        self._bad_run = False  # the previous message was refused: do not repeat the reason
        self._ignored_said = False

    def handlers(self) -> dict[str, Handler]:
        return {"MANUAL_CONTROL": self._on_manual_control}

    def _on_manual_control(self, link: Sender, msg: Any) -> None:
        if msg.target not in (0, self.port.sysid):  # MANUAL_CONTROL names its target in `target`
            return
        try:
            sticks = sticks_from(msg)
        except RefusedError as exc:
            self.refused += 1
            if not self._bad_run:
                self.port.statustext(str(exc)[:50], m.MAV_SEVERITY_WARNING)
            self._bad_run = True
            return
        self._bad_run = False
        if not self.port.vehicle.set_manual_control(sticks):
            if not self._ignored_said:  # COM_RC_IN_MODE takes no MAVLink manual control
                self._ignored_said = True
                self.port.statustext("manual control ignored: COM_RC_IN_MODE", m.MAV_SEVERITY_WARNING)
            return
        self._ignored_said = False
        self.latest = sticks
        self.last_wall = self.port.now()
