"""The telemetry snapshot the streams send, taken from the flight controller and its last controller state."""

from __future__ import annotations

import math
from collections.abc import Sequence

from autopilot.actuator_outputs import output_pwm
from autopilot.common.linalg3 import Vec3
from autopilot.common.rotations import Quat
from autopilot.common.simlink.messages import Slots
from autopilot.flight_controller import FlightController
from autopilot.mavlink.telemetry import Telemetry


def _vec3(x: Sequence[float]) -> Vec3:
    return (x[0], x[1], x[2])


def _quat(x: Sequence[float]) -> Quat:
    return (x[0], x[1], x[2], x[3])


def telemetry_from(fc: FlightController, state_values: tuple[float, ...] | None) -> Telemetry:
    """The snapshot the streams send, from the flight controller and its last published controller state."""
    st = fc.state
    com = fc.commander
    nan3 = (math.nan, math.nan, math.nan)
    v = state_values
    if st is None:
        pos = vel = rates = (0.0, 0.0, 0.0)
        q = (1.0, 0.0, 0.0, 0.0)
    else:
        pos, vel, q, rates = st.position, st.velocity, st.q, st.rates
    af = fc.config.airframe
    thrust = (v[Slots.thrust] / af.max_collective_thrust) if v else 0.0
    return Telemetry(
        time_boot_ms=round(fc.time * 1000),
        position=pos,
        velocity=vel,
        q=q,
        rates=rates,
        armed=fc.armed,
        mode=fc.mode,
        landed=com.landed,
        armable=fc.arming_refusal() is None,  # the arming checks arm() runs (autopilot/checks.py)
        failsafe=fc.failsafe,
        home=fc.config.home,
        q_ref=_quat(v[Slots.q_ref]) if v else q,
        rate_ref=_vec3(v[Slots.rate_ref]) if v else (0.0, 0.0, 0.0),
        thrust_normalized=thrust if math.isfinite(thrust) else 0.0,
        s=_vec3(v[Slots.s]) if v else nan3,
        Ka=_vec3(v[Slots.Ka]) if v else nan3,
        torque=_vec3(v[Slots.torque]) if v else nan3,
        gibbs=_vec3(v[Slots.gibbs]) if v else nan3,
        waypoint=fc.guidance.active,
        mission_count=len(fc.guidance.waypoints),
        mission_finished=fc.guidance.finished,
        battery_voltage=fc.battery.voltage,
        battery_current=fc.battery.current,
        battery_remaining=fc.battery.remaining,
        battery_used_mah=fc.battery.used_mah,
        sensors_health=fc.health.bits,
        imu=fc.last_sensor,
        actuators=fc.last_actuators,
        orbit=fc.orbit,
        outputs=_outputs(fc),
    )


def _outputs(fc: FlightController) -> tuple[int, ...] | None:
    a = fc.last_actuators
    if a is None:
        return None
    return tuple(output_pwm(fc.config.outputs.functions, a.motors, a.armed, fc.actuator_set))
