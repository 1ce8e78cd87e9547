"""The typed messages of the simulator link and their one MAVLink encoding (docs/conventions.md, Simulator link).

sim → autopilot: HIL_SENSOR (IMU, magnetometer, barometer; every step), HIL_GPS (at the GPS rate) and ODOMETRY
(float ground truth for the ideal-feedback mode). autopilot → sim: HIL_ACTUATOR_CONTROLS (motors in PX4 quad-X
order, ω_cmd/ω_max in [0, 1], echoing the sensor ``time_usec``), DEBUG_FLOAT_ARRAY "asmc" (the controller's
per-step state for logging) and, when a ground station injects one, a failure for the simulator to apply as
COMMAND_LONG(MAV_CMD_INJECT_FAILURE) addressed to the simulator component. Every periodic message carries simulated
time in ``time_usec``, the lockstep key; a failure takes effect at the step whose actuator message follows it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple, TypeVar

from autopilot.common.linalg3 import Vec3
from autopilot.common.rotations import Quat
from autopilot.common.simlink.mavframe import FrameError, MessageLayout, mavlink, split

AUTOPILOT_COMPONENT = mavlink.MAV_COMP_ID_AUTOPILOT1
SIMULATOR_COMPONENT = mavlink.MAV_COMP_ID_USER1
LOCKSTEP_FLAG = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
ARMED_MODE = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
HIL_SENSOR_ALL_FIELDS = 0x1FFF  # acc, gyro, mag, abs pressure, diff pressure, pressure alt, temperature
CONTROLLER_STATE_NAME = "asmc"


class HilSensor(NamedTuple):
    time_usec: int
    accel: Vec3  # m/s², body FRD
    gyro: Vec3  # rad/s
    mag: Vec3  # gauss
    abs_pressure: float  # hPa
    pressure_alt: float  # m
    temperature: float  # °C
    updated: int = HIL_SENSOR_ALL_FIELDS  # fields_updated: a sensor that is off clears its bits (HIL_SENSOR_UPDATED_*)


class HilGps(NamedTuple):
    time_usec: int
    lat: float  # deg (1e-7 deg on the wire)
    lon: float  # deg
    alt: float  # m AMSL (mm on the wire)
    velocity: Vec3  # NED m/s (cm/s on the wire)
    eph: float  # m
    epv: float  # m
    fix_type: int = 3
    satellites: int = 12


class Odometry(NamedTuple):
    """Ground truth in float precision: local NED position and velocity, attitude, body rates."""

    time_usec: int
    position: Vec3
    q: Quat
    velocity: Vec3
    rates: Vec3


class ActuatorControls(NamedTuple):
    time_usec: int  # echo of the sensor time it answers
    motors: tuple[float, float, float, float]  # PX4 quad-X order, ω_cmd / ω_max
    armed: bool
    lockstep: bool = True


class InjectFailure(NamedTuple):
    """A failure for the simulator (autopilot/common/failures.py): PX4's unit, type and instance, and the value
    extension (param4)."""

    unit: int
    kind: int
    instance: int
    value: float


class Slots:
    """Where each quantity sits in the controller-state array (DEBUG_FLOAT_ARRAY.data, 58 float32)."""

    s = slice(0, 3)
    Ka = slice(3, 6)
    torque = slice(6, 9)
    q_ref = slice(9, 13)  # D̄ as a quaternion (the shaped command)
    rate_ref = slice(13, 16)  # Ω̄
    accel_ref = slice(16, 19)  # dΩ̄/dt
    gibbs = slice(19, 22)
    q_cmd = slice(22, 26)  # raw attitude command before the reference model
    thrust = 26  # collective thrust command, N
    waypoint = 27  # active waypoint index
    flags = 28  # bit 0 armed, 1 airborne, 2 rotor saturation, 3 large-error mode, 4 mission finished, 5 failsafe
    error_angle = 29  # angle of D̃ against the D̄ given to the attitude controller, rad
    position_est = slice(30, 33)  # the state the controller flew on (equal to truth with truth feedback)
    q_est = slice(33, 37)


FLAG_ARMED, FLAG_AIRBORNE, FLAG_SATURATED, FLAG_LARGE_ERROR, FLAG_FINISHED, FLAG_FAILSAFE = 1, 2, 4, 8, 16, 32
STATE_SIZE = 37


class ControllerState(NamedTuple):
    time_usec: int
    values: tuple[float, ...]  # STATE_SIZE floats laid out as SLOTS


Message = HilSensor | HilGps | Odometry | ActuatorControls | ControllerState | InjectFailure
M = TypeVar("M", bound=Message)

_SENSOR = MessageLayout(mavlink.MAVLink_hil_sensor_message)
_GPS = MessageLayout(mavlink.MAVLink_hil_gps_message)
_ODOM = MessageLayout(mavlink.MAVLink_odometry_message)
_ACT = MessageLayout(mavlink.MAVLink_hil_actuator_controls_message)
_DEBUG = MessageLayout(mavlink.MAVLink_debug_float_array_message)
_COMMAND = MessageLayout(mavlink.MAVLink_command_long_message)
LAYOUTS = {layout.msgid: layout for layout in (_SENSOR, _GPS, _ODOM, _ACT, _DEBUG, _COMMAND)}

# The encoders below write values in these wire orders; fail at import if a pymavlink release ever changes them.
assert _SENSOR.fieldnames[:15] == ["time_usec", "xacc", "yacc", "zacc", "xgyro", "ygyro", "zgyro", "xmag", "ymag",
                                   "zmag", "abs_pressure", "diff_pressure", "pressure_alt", "temperature",
                                   "fields_updated"]  # fmt: skip
assert _GPS.fieldnames == ["time_usec", "lat", "lon", "alt", "eph", "epv", "vel", "vn", "ve", "vd", "cog", "fix_type",
                           "satellites_visible", "id", "yaw"]  # fmt: skip
assert _ODOM.fieldnames[:13] == ["time_usec", "x", "y", "z", "q", "vx", "vy", "vz", "rollspeed", "pitchspeed",
                                 "yawspeed", "pose_covariance", "velocity_covariance"]  # fmt: skip
assert _ACT.fieldnames == ["time_usec", "flags", "controls", "mode"]
assert _DEBUG.fieldnames == ["time_usec", "array_id", "name", "data"]
assert _COMMAND.fieldnames == ["param1", "param2", "param3", "param4", "param5", "param6", "param7", "command",
                               "target_system", "target_component", "confirmation"]  # fmt: skip

_UNKNOWN_COVARIANCE = (math.nan,) + (0.0,) * 20
_NED = mavlink.MAV_FRAME_LOCAL_NED
_FRD = mavlink.MAV_FRAME_BODY_FRD
_SIM_ESTIMATOR = mavlink.MAV_ESTIMATOR_TYPE_NAIVE


def _i16(x: float) -> int:
    return max(-32768, min(32767, round(x)))


# Each message type's wire values (ordered_fieldnames order, arrays flattened) and back. encode frames the first,
# decode reads the second from a frame, and delivered() packs and unpacks the payload without the framing.


def _sensor_values(msg: HilSensor) -> tuple[Any, ...]:
    a, g, m = msg.accel, msg.gyro, msg.mag
    return (msg.time_usec, a[0], a[1], a[2], g[0], g[1], g[2], m[0], m[1], m[2], msg.abs_pressure, 0.0,
            msg.pressure_alt, msg.temperature, msg.updated)  # fmt: skip


def _sensor(v: tuple) -> HilSensor:
    return HilSensor(v[0], v[1:4], v[4:7], v[7:10], v[10], v[12], v[13], v[14])


def _odometry_values(msg: Odometry) -> tuple[Any, ...]:
    p, q, v, w = msg.position, msg.q, msg.velocity, msg.rates
    return (msg.time_usec, p[0], p[1], p[2], *q, v[0], v[1], v[2], w[0], w[1], w[2])


_ODOMETRY_TAIL = (*_UNKNOWN_COVARIANCE, *_UNKNOWN_COVARIANCE, _NED, _NED, 0, _SIM_ESTIMATOR, 100)


def _odometry(v: tuple) -> Odometry:
    return Odometry(v[0], v[1:4], v[4:8], v[8:11], v[11:14])


def _gps_values(msg: HilGps) -> tuple[Any, ...]:
    v = msg.velocity
    ground_speed = math.hypot(v[0], v[1])
    cog = round(math.degrees(math.atan2(v[1], v[0])) % 360.0 * 100.0) % 36000
    return (msg.time_usec, round(msg.lat * 1e7), round(msg.lon * 1e7), round(msg.alt * 1000.0),
            min(65534, round(msg.eph * 100)), min(65534, round(msg.epv * 100)),
            min(65534, round(ground_speed * 100)), _i16(v[0] * 100), _i16(v[1] * 100), _i16(v[2] * 100),
            cog, msg.fix_type, msg.satellites)  # fmt: skip


def _gps(v: tuple) -> HilGps:
    return HilGps(v[0], v[1] * 1e-7, v[2] * 1e-7, v[3] * 1e-3, (v[7] * 0.01, v[8] * 0.01, v[9] * 0.01),
                  v[4] * 0.01, v[5] * 0.01, v[11], v[12])  # fmt: skip


_NO_CONTROLS = (0.0,) * 12


def _actuator_values(msg: ActuatorControls) -> tuple[Any, ...]:
    return (msg.time_usec, LOCKSTEP_FLAG if msg.lockstep else 0, *msg.motors, *_NO_CONTROLS,
            ARMED_MODE if msg.armed else 0)  # fmt: skip


def _actuators(v: tuple) -> ActuatorControls:
    return ActuatorControls(v[0], v[2:6], bool(v[18] & ARMED_MODE), bool(v[1] & LOCKSTEP_FLAG))


_STATE_NAME = CONTROLLER_STATE_NAME.encode()


def _state_values(msg: ControllerState) -> tuple[Any, ...]:
    return (msg.time_usec, 0, _STATE_NAME, *msg.values)


_STATE_FIELD = _STATE_NAME.ljust(10, b"\0")  # the name as DEBUG_FLOAT_ARRAY's char[10] unpacks


def _state(v: tuple) -> ControllerState:
    if v[2] != _STATE_FIELD:
        name = v[2].rstrip(b"\0").decode(errors="replace")
        if name != CONTROLLER_STATE_NAME:
            raise FrameError(f"unexpected DEBUG_FLOAT_ARRAY {name!r}")
    return ControllerState(v[0], v[3 : 3 + STATE_SIZE])


def _failure_values(msg: InjectFailure) -> tuple[Any, ...]:
    return (
        float(msg.unit),
        float(msg.kind),
        float(msg.instance),
        msg.value,
        0.0,
        0.0,
        0.0,
        mavlink.MAV_CMD_INJECT_FAILURE,
    )


def _failure(v: tuple) -> InjectFailure:
    if v[7] != mavlink.MAV_CMD_INJECT_FAILURE:
        raise FrameError(f"unexpected COMMAND_LONG {v[7]}")
    if not all(math.isfinite(x) for x in v[:3]):
        raise FrameError("INJECT_FAILURE with a non-finite unit, type or instance")
    return InjectFailure(round(v[0]), round(v[1]), round(v[2]), v[3])


def _no_tail(msg: Any, sysid: int) -> tuple[Any, ...]:
    return ()


def _sensor_tail(msg: HilSensor, sysid: int) -> tuple[Any, ...]:
    return (0,)  # id


def _odometry_tail(msg: Odometry, sysid: int) -> tuple[Any, ...]:
    return _ODOMETRY_TAIL


def _gps_tail(msg: HilGps, sysid: int) -> tuple[Any, ...]:
    return (0, 0)  # id, yaw


def _state_tail(msg: ControllerState, sysid: int) -> tuple[Any, ...]:
    return (0.0,) * (58 - len(msg.values))


def _failure_tail(msg: InjectFailure, sysid: int) -> tuple[Any, ...]:
    return (sysid, SIMULATOR_COMPONENT, 0)  # target system and component, confirmation


class _Codec(NamedTuple):
    layout: MessageLayout
    compid: int  # the sender's component
    values: Callable[[Any], tuple[Any, ...]]  # message → the leading wire values, those ``message`` reads
    tail: Callable[[Any, int], tuple[Any, ...]]  # (message, sysid) → the rest of the payload (read by no one)
    message: Callable[[tuple], Any]  # wire values → message


_CODECS: dict[type, _Codec] = {
    HilSensor: _Codec(_SENSOR, SIMULATOR_COMPONENT, _sensor_values, _sensor_tail, _sensor),
    Odometry: _Codec(_ODOM, SIMULATOR_COMPONENT, _odometry_values, _odometry_tail, _odometry),
    HilGps: _Codec(_GPS, SIMULATOR_COMPONENT, _gps_values, _gps_tail, _gps),
    ActuatorControls: _Codec(_ACT, AUTOPILOT_COMPONENT, _actuator_values, _no_tail, _actuators),
    ControllerState: _Codec(_DEBUG, AUTOPILOT_COMPONENT, _state_values, _state_tail, _state),
    InjectFailure: _Codec(_COMMAND, AUTOPILOT_COMPONENT, _failure_values, _failure_tail, _failure),
}
_BY_ID = {c.layout.msgid: c for c in _CODECS.values()}
# How many leading wire values each message is read back from, and their struct (the payload's own codes).
_READS = {_SENSOR: 15, _ODOM: 14, _GPS: 13, _ACT: 19, _DEBUG: 3 + STATE_SIZE, _COMMAND: 8}
_HEADS = {t: c.layout.head(_READS[c.layout]) for t, c in _CODECS.items()}


def encode(msg: Message, seq: int = 0, sysid: int = 1) -> bytes:
    """One MAVLink 2 frame for a link message. Simulator messages carry the simulator's component id."""
    c = _CODECS.get(type(msg))
    if c is None:
        raise TypeError(f"not a simulator-link message: {type(msg).__name__}")
    return c.layout.frame(c.values(msg) + c.tail(msg, sysid), seq, sysid, c.compid)


def decode(frame: bytes) -> Message:
    """The typed message in one frame; FrameError if it is malformed or not a link message."""
    layout, v, _, _ = split(frame, LAYOUTS)
    return _BY_ID[layout.msgid].message(v)


def delivered(msg: M) -> M:
    """``decode(encode(msg))`` without the framing: the message as the link delivers it.

    Only the payload's packing changes values (float32 fields, the wire scalings computed by the encoder); the
    framing around it (header, MAVLink 2's trailing-zero truncation, CRC) gives back the payload's bytes exactly.
    So the fields the decoder reads are packed and unpacked with the payload's own struct codes, and nothing else
    is done (the in-process runner's loop; tests check it equals the full round trip)."""
    c = _CODECS[type(msg)]
    head = _HEADS[type(msg)]
    return c.message(head.unpack(head.pack(*c.values(msg))))
