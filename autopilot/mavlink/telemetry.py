"""A snapshot of the vehicle for the telemetry streams, taken once per control step."""

from __future__ import annotations

from typing import Any, NamedTuple

from autopilot.common.geo import GeoPoint
from autopilot.common.linalg3 import Vec3
from autopilot.common.modes import LandedState, Mode
from autopilot.common.rotations import Quat
from autopilot.common.simlink.messages import ActuatorControls, HilSensor
from autopilot.control.orbit import Orbit


class Telemetry(NamedTuple):
    time_boot_ms: int  # simulated time since simulation start
    position: Vec3  # NED about home, m
    velocity: Vec3  # NED, m/s
    q: Quat  # body-to-world
    rates: Vec3  # body, rad/s
    armed: bool
    mode: Mode
    landed: LandedState
    armable: bool  # pre-arm checks pass (SYS_STATUS PREARM_CHECK health bit)
    failsafe: str | None
    home: GeoPoint
    q_ref: Quat  # attitude target (D̄)
    rate_ref: Vec3
    thrust_normalized: float  # collective thrust command, 1.0 = 4 × rotor maximum (docs/conventions.md, Thrust)
    s: Vec3  # ASMC sliding variable (NaN for PD)
    Ka: Vec3
    torque: Vec3
    gibbs: Vec3
    waypoint: int  # active mission item
    mission_count: int
    mission_finished: bool
    battery_voltage: float = 16.8  # V
    battery_current: float = 0.0  # A
    battery_remaining: float = 1.0  # 0..1
    battery_used_mah: float = 0.0
    mission_seq: int = 0  # MISSION_CURRENT fields, filled in by the mission service
    mission_total: int = 0xFFFF
    mission_state: int = 1  # NO_MISSION
    sensors_health: int = -1  # SYS_STATUS health bits of the sensors (autopilot/health.py); -1: all healthy
    imu: HilSensor | None = None  # the last HIL_SENSOR stepped with (HIGHRES_IMU, SCALED_IMU, SCALED_PRESSURE)
    actuators: ActuatorControls | None = None  # the last step's motor outputs (SERVO_OUTPUT_RAW)
    modes_seq: int | None = None  # AVAILABLE_MODES_MONITOR seq (standard-modes service); None: never changed
    orbit: Orbit | None = None  # the orbit flown, in ORBIT mode (ORBIT_EXECUTION_STATUS)
    outputs: tuple[int, ...] | None = None  # PWM µs of the eight outputs by function (ACTUATOR_OUTPUT_STATUS)
    batteries: tuple[Any, ...] = ()  # other components' batteries (battery_service.Battery), after the own one
