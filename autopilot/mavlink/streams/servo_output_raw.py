"""SERVO_OUTPUT_RAW (36): the four motor outputs of the last step as PWM µs, PX4 SITL's mapping (pwm_out_sim).

PX4's simulator output module maps a motor's normalised command u ∈ [0, 1] linearly onto [1000, 2000] µs
(PWM_SIM_PWM_MIN/MAX_MAGIC) and sends 900 µs (PWM_SIM_DISARMED_MAGIC) while disarmed; here u is the rotor command
ω_cmd/ω_max of HIL_ACTUATOR_CONTROLS, in PX4's quad-X motor order on servo1..4. Armed on the ground the motors idle
just above 1000 µs. Channels 5..16 are unused (0). Nothing is sent before the first step.
"""

import math

from autopilot.common.mavlink_dialect import common as m
from autopilot.mavlink.streams.stream import Stream

PWM_MIN = 1000  # µs, u = 0
PWM_MAX = 2000  # µs, u = 1
PWM_DISARMED = 900  # µs


def pwm(u: float, armed: bool) -> int:
    if not armed:
        return PWM_DISARMED
    u = min(max(u, 0.0), 1.0) if math.isfinite(u) else 0.0
    return round(PWM_MIN + (PWM_MAX - PWM_MIN) * u)


def send(mav, t) -> bool:
    if t.actuators is None:
        return False
    a = t.actuators
    motors = [pwm(u, a.armed) for u in a.motors]
    mav.servo_output_raw_send(a.time_usec & 0xFFFFFFFF, 0, *motors, 0, 0, 0, 0)
    return True


# PX4: SERVO_OUTPUT_RAW_0 at 1 Hz in the NORMAL set, 10 Hz in ONBOARD.
STREAM = Stream("SERVO_OUTPUT_RAW", m.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, 1.0, 10.0, send)
