"""ACTUATOR_OUTPUT_STATUS (375): the PWM µs of the eight outputs by their PWM_MAIN_FUNCn function
(autopilot/actuator_outputs.py); on request only (MAVSDK's set_rate_actuator_output_status), as in PX4's
default stream sets. Nothing is sent before the first step."""

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream

SLOTS = 32  # the message's actuator array


def send(mav, t) -> bool:
    if t.outputs is None:
        return False
    values = [float(v) for v in t.outputs] + [0.0] * (SLOTS - len(t.outputs))
    time_usec = t.actuators.time_usec if t.actuators is not None else t.time_boot_ms * 1000
    mav.actuator_output_status_send(time_usec, len(t.outputs), values)
    return True


STREAM = Stream("ACTUATOR_OUTPUT_STATUS", m.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS, 0.0, 0.0, send)
