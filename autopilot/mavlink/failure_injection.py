"""MAV_CMD_INJECT_FAILURE (420), PX4's failure injection: refused while SYS_FAILURE_EN is 0, UNSUPPORTED for the
combinations neither PX4 nor this project's extensions implement, otherwise ACCEPTED and put in force where the
failure lives (autopilot/common/failures.py): the battery in the flight controller, sensors, GPS and motors in the
simulator, and a MAVLink outage (an extension: PX4 answers ``mavlink_signal`` UNSUPPORTED) here, after the ACK.
The ACK of a failure the simulator applies waits until the failure shows in the sensor samples the vehicle steps.
"""

from __future__ import annotations

import math

from autopilot.common.failures import Failure, FailureError, Kind, Unit
from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.commands import Command, Result
from autopilot.mavlink.port import Port, Sender

DISABLED = "failure injection disabled (SYS_FAILURE_EN = 0)"


def inject_failure(port: Port, link: Sender, c: Command) -> Result:
    p = c.params
    v = port.vehicle
    if not v.failure_injection_enabled:
        return Result(m.MAV_RESULT_DENIED, DISABLED)
    value = p[3]
    if not math.isfinite(value) or value == 0:  # unset: an IMU failure takes the vehicle's SYS_FAIL_{G,A}_*
        try:
            magnitude = v.failure_magnitude(Unit(int(p[0])), Kind(int(p[1])))
        except (ValueError, OverflowError):  # unknown numbers: from_numbers says so
            magnitude = None
        value = value if magnitude is None else magnitude
    try:
        f = Failure.from_numbers(p[0], p[1], p[2], value)
    except FailureError as exc:
        return Result(m.MAV_RESULT_UNSUPPORTED, f"inject failure: {exc}")
    if f.unit is Unit.MAVLINK_SIGNAL:
        seconds = f.value if f.kind.name == "OFF" else 0.0
        return Result(m.MAV_RESULT_ACCEPTED, then=lambda: port.link_outage(seconds))
    ok, why = v.inject_failure(f)
    if not ok:
        return Result(m.MAV_RESULT_DENIED, f"inject failure: {why}")
    # ACCEPTED once the failure shows in the sensor data: a client that records SCALED_IMU from the ACK on (PX4's
    # suite) sees only samples with it, none from the step or two the simulator takes to apply it
    return Result(m.MAV_RESULT_ACCEPTED, until=v.failures_in_force)
