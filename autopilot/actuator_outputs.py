"""PX4's actuator outputs: which function drives each of the eight PWM_MAIN outputs (PWM_MAIN_FUNCn), the six
"peripheral via actuator set" values DO_SET_ACTUATOR sets, and the PWM µs of each output that
ACTUATOR_OUTPUT_STATUS reports.

PX4 SITL's output module maps a value linearly onto [1000, 2000] µs and sends 900 µs for an output that is
disarmed or has no value (its PWM_SIM_* constants, SERVO_OUTPUT_RAW's mapping here: a motor's command u ∈ [0, 1],
an actuator-set value v ∈ [−1, 1] as (v + 1) / 2); a disabled output (function 0) reports 0. PWM_MAIN_MIN/MAX/DIS
are stored without effect, as PX4 SITL's simulated outputs ignore them too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from autopilot.paramspec import INT, OUTPUTS, px4

OUTPUT_COUNT = 8
ACTUATOR_SETS = 6
MOTOR_1, MOTOR_12 = 101, 112  # PX4's output functions "motor 1..12"
PERIPHERAL_1 = 301  # "peripheral via actuator set 1..6": 301..306
PWM_MIN, PWM_MAX, PWM_DISARMED = 1000, 2000, 900  # µs (PX4 SITL's pwm_out_sim)
UNSET = (math.nan,) * ACTUATOR_SETS  # an actuator set nobody has set: NaN, as PX4's


@dataclass(frozen=True)
class OutputParams:
    functions: tuple[int, ...] = px4(
        (101, 102, 103, 104, 0, 0, 0, 0),
        "PWM_MAIN_FUNC",
        0,
        2100,
        "",
        "output function: 0 disabled, 101-112 motor n, 301-306 peripheral via actuator set n",
        conv=INT,
        axes=OUTPUTS,
        sep="",
        modelled="0, motors 101-104 (quad-X), actuator sets 301-306; other functions report 0",
    )


def set_actuators(current: Sequence[float], values: Sequence[float]) -> tuple[float, ...]:
    """DO_SET_ACTUATOR: the six values after the command's (NaN: unchanged); raises ValueError for one outside
    [−1, 1]."""
    out = list(current)
    for i, v in enumerate(values[:ACTUATOR_SETS]):
        if math.isnan(v):
            continue
        if not -1.0 <= v <= 1.0:
            raise ValueError(f"actuator {i + 1}: {v:g} is outside [-1, 1]")
        out[i] = float(v)
    return tuple(out)


def _pwm(u: float) -> int:
    return round(PWM_MIN + (PWM_MAX - PWM_MIN) * min(max(u, 0.0), 1.0))


def output_pwm(
    functions: Sequence[int], motors: Sequence[float] | None, armed: bool, actuator_set: Sequence[float]
) -> list[int]:
    """The PWM µs of each output: ``motors`` the rotor commands ω_cmd/ω_max (quad-X order, None before the first
    step), ``actuator_set`` the DO_SET_ACTUATOR values."""
    out = []
    for f in functions:
        if f == 0 or not (MOTOR_1 <= f <= MOTOR_12 or PERIPHERAL_1 <= f < PERIPHERAL_1 + ACTUATOR_SETS):
            out.append(0)
            continue
        if MOTOR_1 <= f <= MOTOR_12:
            k = f - MOTOR_1
            u = motors[k] if motors is not None and k < len(motors) else math.nan
        else:
            v = actuator_set[f - PERIPHERAL_1]
            u = (v + 1.0) / 2.0
        out.append(_pwm(u) if armed and math.isfinite(u) else PWM_DISARMED)
    return out
