"""The simulator-link codec against pymavlink, both directions, plus malformed input.

Our frames must be byte-identical to pymavlink's for the same field values, pymavlink must parse them to the
same values, decode(encode(m)) must round-trip (float32 / wire scalings), and anything malformed must raise
mavframe.FrameError and nothing else.
"""

from __future__ import annotations

import math
import os
import struct

os.environ["MAVLINK20"] = "1"  # before pymavlink is imported (mavframe sets it too)

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from autopilot.common.simlink import mavframe, messages
from autopilot.common.simlink.messages import (
    ActuatorControls,
    ControllerState,
    HilGps,
    HilSensor,
    InjectFailure,
    Odometry,
)

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

SIM = mavlink.MAV_COMP_ID_USER1
AUTOPILOT = mavlink.MAV_COMP_ID_AUTOPILOT1


def f32(x: float) -> float:
    return float(np.float32(x))


def f32s(xs) -> tuple[float, ...]:
    return tuple(f32(x) for x in xs)


# --- strategies ---------------------------------------------------------------------------------------------

real = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(real, real, real)
time_usec = st.integers(min_value=0, max_value=2**64 - 1)
seq_st = st.integers(min_value=0, max_value=255)
sysid_st = st.integers(min_value=1, max_value=255)

hil_sensor = st.builds(HilSensor, time_usec, vec3, vec3, vec3, real, real, real, st.integers(0, 0x1FFF))
hil_gps = st.builds(
    HilGps,
    time_usec,
    st.floats(min_value=-90.0, max_value=90.0),
    st.floats(min_value=-180.0, max_value=180.0),
    st.floats(min_value=-1000.0, max_value=10000.0),
    st.tuples(*([st.floats(min_value=-300.0, max_value=300.0)] * 3)),
    st.floats(min_value=0.0, max_value=600.0),
    st.floats(min_value=0.0, max_value=600.0),
    st.integers(min_value=0, max_value=8),
    st.integers(min_value=0, max_value=255),
)
odometry = st.builds(Odometry, time_usec, vec3, st.tuples(real, real, real, real), vec3, vec3)
actuators = st.builds(
    ActuatorControls,
    time_usec,
    st.tuples(*([st.floats(min_value=0.0, max_value=1.0)] * 4)),
    st.booleans(),
    st.booleans(),
)
controller_state = st.builds(ControllerState, time_usec, st.tuples(*([real] * messages.STATE_SIZE)))
inject_failure = st.builds(
    InjectFailure,
    st.integers(0, 255),
    st.integers(0, 7),
    st.integers(0, 8),
    st.floats(width=32, allow_nan=False, allow_infinity=False),
)
any_message = st.one_of(hil_sensor, hil_gps, odometry, actuators, controller_state, inject_failure)


# --- the same values through pymavlink ----------------------------------------------------------------------


def pymavlink_message(msg, sysid: int = 1):
    """(pymavlink message, component id) carrying what messages.py documents for each link message."""
    if isinstance(msg, HilSensor):
        a, g, m = msg.accel, msg.gyro, msg.mag
        return mavlink.MAVLink_hil_sensor_message(
            time_usec=msg.time_usec, xacc=a[0], yacc=a[1], zacc=a[2], xgyro=g[0], ygyro=g[1], zgyro=g[2],
            xmag=m[0], ymag=m[1], zmag=m[2], abs_pressure=msg.abs_pressure, diff_pressure=0.0,
            pressure_alt=msg.pressure_alt, temperature=msg.temperature, fields_updated=msg.updated, id=0,
        ), SIM  # fmt: skip
    if isinstance(msg, HilGps):
        vn, ve, vd = msg.velocity
        return mavlink.MAVLink_hil_gps_message(
            time_usec=msg.time_usec, fix_type=msg.fix_type, lat=round(msg.lat * 1e7), lon=round(msg.lon * 1e7),
            alt=round(msg.alt * 1000), eph=round(msg.eph * 100), epv=round(msg.epv * 100),
            vel=round(math.hypot(vn, ve) * 100), vn=round(vn * 100), ve=round(ve * 100), vd=round(vd * 100),
            cog=round((math.degrees(math.atan2(ve, vn)) % 360.0) * 100) % 36000,
            satellites_visible=msg.satellites, id=0, yaw=0,
        ), SIM  # fmt: skip
    if isinstance(msg, Odometry):
        p, q, v, w = msg.position, msg.q, msg.velocity, msg.rates
        unknown = [math.nan] + [0.0] * 20  # MAVLink: NaN in the first element = covariance unknown
        return mavlink.MAVLink_odometry_message(
            time_usec=msg.time_usec, frame_id=mavlink.MAV_FRAME_LOCAL_NED,
            child_frame_id=mavlink.MAV_FRAME_LOCAL_NED, x=p[0], y=p[1], z=p[2], q=list(q), vx=v[0], vy=v[1],
            vz=v[2], rollspeed=w[0], pitchspeed=w[1], yawspeed=w[2], pose_covariance=unknown,
            velocity_covariance=unknown, reset_counter=0, estimator_type=mavlink.MAV_ESTIMATOR_TYPE_NAIVE,
            quality=100,
        ), SIM  # fmt: skip
    if isinstance(msg, ActuatorControls):
        return mavlink.MAVLink_hil_actuator_controls_message(
            time_usec=msg.time_usec, controls=list(msg.motors) + [0.0] * 12,
            mode=mavlink.MAV_MODE_FLAG_SAFETY_ARMED if msg.armed else 0,
            flags=mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if msg.lockstep else 0,
        ), AUTOPILOT  # fmt: skip
    if isinstance(msg, ControllerState):
        return mavlink.MAVLink_debug_float_array_message(
            time_usec=msg.time_usec, name=b"asmc", array_id=0,
            data=list(msg.values) + [0.0] * (58 - len(msg.values)),
        ), AUTOPILOT  # fmt: skip
    if isinstance(msg, InjectFailure):
        return mavlink.MAVLink_command_long_message(
            target_system=sysid, target_component=SIM, command=mavlink.MAV_CMD_INJECT_FAILURE, confirmation=0,
            param1=msg.unit, param2=msg.kind, param3=msg.instance, param4=msg.value, param5=0, param6=0, param7=0,
        ), AUTOPILOT  # fmt: skip
    raise AssertionError(type(msg))


def pymavlink_pack(msg, seq: int, sysid: int) -> bytes:
    pm, comp = pymavlink_message(msg, sysid)
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=comp)
    mav.seq = seq
    return bytes(pm.pack(mav))


def pymavlink_decode(frame: bytes):
    return mavlink.MAVLink(None).decode(bytearray(frame))


def test_component_ids() -> None:
    assert messages.SIMULATOR_COMPONENT == SIM
    assert messages.AUTOPILOT_COMPONENT == AUTOPILOT == 1


# --- byte identity with pymavlink ---------------------------------------------------------------------------


@SETTINGS
@given(any_message, seq_st, sysid_st)
def test_encode_is_byte_identical_to_pymavlink(msg, seq, sysid) -> None:
    assert messages.encode(msg, seq=seq, sysid=sysid) == pymavlink_pack(msg, seq, sysid)


def test_encode_defaults_and_zero_payload() -> None:
    # all-zero payloads keep one byte (MAVLink 2 truncation), like pymavlink
    msg = ActuatorControls(0, (0.0, 0.0, 0.0, 0.0), False, False)
    frame = messages.encode(msg)
    assert frame == pymavlink_pack(msg, 0, 1)
    assert frame[1] == 1 and len(frame) == 10 + 1 + 2
    assert messages.decode(frame) == msg
    with pytest.raises(TypeError):
        messages.encode(("not", "a", "message"))  # type: ignore[arg-type]


# --- pymavlink parses our frames ----------------------------------------------------------------------------


@SETTINGS
@given(hil_sensor, seq_st, sysid_st)
def test_pymavlink_parses_hil_sensor(msg, seq, sysid) -> None:
    d = pymavlink_decode(messages.encode(msg, seq, sysid))
    assert d.get_type() == "HIL_SENSOR"
    assert (d.get_seq(), d.get_srcSystem(), d.get_srcComponent()) == (seq, sysid, SIM)
    assert d.time_usec == msg.time_usec
    assert (d.xacc, d.yacc, d.zacc) == f32s(msg.accel)
    assert (d.xgyro, d.ygyro, d.zgyro) == f32s(msg.gyro)
    assert (d.xmag, d.ymag, d.zmag) == f32s(msg.mag)
    assert d.abs_pressure == f32(msg.abs_pressure)
    assert d.diff_pressure == 0.0
    assert d.pressure_alt == f32(msg.pressure_alt)
    assert d.temperature == f32(msg.temperature)
    assert d.fields_updated == msg.updated


@SETTINGS
@given(hil_gps, seq_st, sysid_st)
def test_pymavlink_parses_hil_gps(msg, seq, sysid) -> None:
    d = pymavlink_decode(messages.encode(msg, seq, sysid))
    assert d.get_type() == "HIL_GPS"
    assert (d.get_seq(), d.get_srcSystem(), d.get_srcComponent()) == (seq, sysid, SIM)
    assert d.time_usec == msg.time_usec
    assert abs(d.lat - msg.lat * 1e7) <= 0.5 + 1e-6
    assert abs(d.lon - msg.lon * 1e7) <= 0.5 + 1e-6
    assert abs(d.alt - msg.alt * 1e3) <= 0.5 + 1e-6
    assert abs(d.eph - msg.eph * 100) <= 0.5 + 1e-9 and abs(d.epv - msg.epv * 100) <= 0.5 + 1e-9
    vn, ve, vd = msg.velocity
    assert abs(d.vn - vn * 100) <= 0.5 + 1e-9
    assert abs(d.ve - ve * 100) <= 0.5 + 1e-9
    assert abs(d.vd - vd * 100) <= 0.5 + 1e-9
    speed = math.hypot(vn, ve)
    assert abs(d.vel - speed * 100) <= 0.5 + 1e-9
    assert 0 <= d.cog < 36000
    if speed > 0.01:
        course = math.degrees(math.atan2(ve, vn))
        assert abs((d.cog / 100 - course + 180) % 360 - 180) <= 0.005 + 1e-9
    assert d.fix_type == msg.fix_type and d.satellites_visible == msg.satellites


@SETTINGS
@given(odometry, seq_st, sysid_st)
def test_pymavlink_parses_odometry(msg, seq, sysid) -> None:
    d = pymavlink_decode(messages.encode(msg, seq, sysid))
    assert d.get_type() == "ODOMETRY"
    assert (d.get_seq(), d.get_srcSystem(), d.get_srcComponent()) == (seq, sysid, SIM)
    assert d.time_usec == msg.time_usec
    assert (d.x, d.y, d.z) == f32s(msg.position)
    assert tuple(d.q) == f32s(msg.q)
    assert (d.vx, d.vy, d.vz) == f32s(msg.velocity)
    assert (d.rollspeed, d.pitchspeed, d.yawspeed) == f32s(msg.rates)
    assert math.isnan(d.pose_covariance[0]) and math.isnan(d.velocity_covariance[0])
    assert d.frame_id == mavlink.MAV_FRAME_LOCAL_NED
    assert d.estimator_type == mavlink.MAV_ESTIMATOR_TYPE_NAIVE


@SETTINGS
@given(actuators, seq_st, sysid_st)
def test_pymavlink_parses_actuator_controls(msg, seq, sysid) -> None:
    d = pymavlink_decode(messages.encode(msg, seq, sysid))
    assert d.get_type() == "HIL_ACTUATOR_CONTROLS"
    assert (d.get_seq(), d.get_srcSystem(), d.get_srcComponent()) == (seq, sysid, AUTOPILOT)
    assert d.time_usec == msg.time_usec
    assert tuple(d.controls[:4]) == f32s(msg.motors)
    assert tuple(d.controls[4:]) == (0.0,) * 12
    assert bool(d.mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED) == msg.armed
    assert d.flags == (mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if msg.lockstep else 0)


@SETTINGS
@given(controller_state, seq_st, sysid_st)
def test_pymavlink_parses_controller_state(msg, seq, sysid) -> None:
    d = pymavlink_decode(messages.encode(msg, seq, sysid))
    assert d.get_type() == "DEBUG_FLOAT_ARRAY"
    assert (d.get_seq(), d.get_srcSystem(), d.get_srcComponent()) == (seq, sysid, AUTOPILOT)
    assert d.time_usec == msg.time_usec
    assert d.name == "asmc"
    assert tuple(d.data[: messages.STATE_SIZE]) == f32s(msg.values)
    assert tuple(d.data[messages.STATE_SIZE :]) == (0.0,) * (58 - messages.STATE_SIZE)


# --- our round trip -----------------------------------------------------------------------------------------


@SETTINGS
@given(hil_sensor)
def test_round_trip_hil_sensor(msg) -> None:
    out = messages.decode(messages.encode(msg))
    assert isinstance(out, HilSensor)
    assert out.time_usec == msg.time_usec
    assert out.accel == f32s(msg.accel) and out.gyro == f32s(msg.gyro) and out.mag == f32s(msg.mag)
    assert out.abs_pressure == f32(msg.abs_pressure)
    assert out.pressure_alt == f32(msg.pressure_alt)
    assert out.temperature == f32(msg.temperature)


@SETTINGS
@given(hil_gps)
def test_round_trip_hil_gps(msg) -> None:
    out = messages.decode(messages.encode(msg))
    assert isinstance(out, HilGps)
    assert out.time_usec == msg.time_usec
    assert out.lat == pytest.approx(msg.lat, abs=0.5e-7 + 1e-12)
    assert out.lon == pytest.approx(msg.lon, abs=0.5e-7 + 1e-12)
    assert out.alt == pytest.approx(msg.alt, abs=0.5e-3 + 1e-9)
    for a, b in zip(out.velocity, msg.velocity):
        assert a == pytest.approx(b, abs=0.005 + 1e-9)
    assert out.eph == pytest.approx(msg.eph, abs=0.005 + 1e-9)
    assert out.epv == pytest.approx(msg.epv, abs=0.005 + 1e-9)
    assert (out.fix_type, out.satellites) == (msg.fix_type, msg.satellites)


@SETTINGS
@given(odometry)
def test_round_trip_odometry(msg) -> None:
    out = messages.decode(messages.encode(msg))
    assert isinstance(out, Odometry)
    assert out.time_usec == msg.time_usec
    assert out.position == f32s(msg.position) and out.q == f32s(msg.q)
    assert out.velocity == f32s(msg.velocity) and out.rates == f32s(msg.rates)


@SETTINGS
@given(actuators)
def test_round_trip_actuator_controls(msg) -> None:
    out = messages.decode(messages.encode(msg))
    assert isinstance(out, ActuatorControls)
    assert out.time_usec == msg.time_usec
    assert out.motors == f32s(msg.motors)
    assert out.armed is msg.armed and out.lockstep is msg.lockstep


@SETTINGS
@given(inject_failure)
def test_round_trip_inject_failure(msg) -> None:
    assert messages.decode(messages.encode(msg)) == msg


@SETTINGS
@given(controller_state)
def test_round_trip_controller_state(msg) -> None:
    out = messages.decode(messages.encode(msg))
    assert isinstance(out, ControllerState)
    assert out.time_usec == msg.time_usec
    assert len(out.values) == messages.STATE_SIZE
    assert out.values == f32s(msg.values)


@SETTINGS
@given(any_message, seq_st, sysid_st)
def test_split_reports_ids(msg, seq, sysid) -> None:
    layout, values, sid, cid = mavframe.split(messages.encode(msg, seq, sysid), messages.LAYOUTS)
    assert sid == sysid
    assert cid == (AUTOPILOT if isinstance(msg, (ActuatorControls, ControllerState, InjectFailure)) else SIM)
    assert len(values) == len(layout.struct.unpack(bytes(layout.size)))


# --- malformed input ----------------------------------------------------------------------------------------

SAMPLES = [
    HilSensor(123456789, (0.1, -0.2, -9.81), (0.01, 0.02, -0.03), (0.2, 0.0, 0.4), 955.0, 488.0, 15.0),
    HilGps(5_000_000, 47.397742, 8.545594, 488.5, (1.0, -2.0, 0.5), 0.3, 0.4),
    Odometry(42, (1.0, 2.0, -3.0), (0.9, 0.1, -0.3, 0.2), (0.5, 0.0, -0.1), (0.01, -0.02, 0.3)),
    ActuatorControls(10_000, (0.5, 0.51, 0.49, 0.5), True),
    ControllerState(77, tuple(float(i) + 0.5 for i in range(messages.STATE_SIZE))),
]


def assert_frame_error(data: bytes) -> None:
    with pytest.raises(mavframe.FrameError):
        messages.decode(data)


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda m: type(m).__name__)
def test_every_truncation_and_extension_is_rejected(msg) -> None:
    frame = messages.encode(msg, seq=3, sysid=7)
    assert messages.decode(frame) is not None
    for n in range(len(frame)):
        assert_frame_error(frame[:n])
    assert_frame_error(frame + b"\0")
    assert_frame_error(frame + frame)


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda m: type(m).__name__)
def test_every_single_byte_corruption_is_rejected(msg) -> None:
    """Exhaustive: any byte of a valid frame replaced by any other value raises FrameError."""
    frame = messages.encode(msg, seq=200, sysid=9)
    for i in range(len(frame)):
        for x in range(1, 256):
            bad = bytearray(frame)
            bad[i] ^= x
            try:
                messages.decode(bytes(bad))
            except mavframe.FrameError:
                continue
            raise AssertionError(f"byte {i} ^ {x:#04x} accepted")


def test_bad_crc_wrong_stx_unknown_id_empty() -> None:
    frame = bytearray(messages.encode(SAMPLES[0]))
    bad = bytearray(frame)
    bad[-1] ^= 0xFF
    with pytest.raises(mavframe.FrameError, match="CRC"):
        messages.decode(bytes(bad))
    bad = bytearray(frame)
    bad[0] = 0xFE  # MAVLink 1 magic
    assert_frame_error(bytes(bad))
    assert_frame_error(b"")
    assert_frame_error(b"\xfd")
    # a valid MAVLink 2 frame of a message the link does not carry
    hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 0, 3)
    hb_frame = bytes(hb.pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1)))
    assert pymavlink_decode(hb_frame).get_type() == "HEARTBEAT"
    with pytest.raises(mavframe.FrameError, match="message id"):
        messages.decode(hb_frame)
    # a DEBUG_FLOAT_ARRAY that is not the controller state
    other = mavlink.MAVLink_debug_float_array_message(time_usec=1, name=b"other", array_id=0, data=[1.0] * 58)
    assert_frame_error(bytes(other.pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1))))
    # unsupported incompat flag
    bad = bytearray(frame)
    bad[2] = 0x02
    assert_frame_error(bytes(bad))


def _with_crc(layout: mavframe.MessageLayout, payload: bytes, seq: int = 0) -> bytes:
    """A frame with a correct CRC around an arbitrary payload (of any length)."""
    msgid = layout.msgid
    head = mavframe.HEADER.pack(0xFD, len(payload), 0, 0, seq, 1, 1, msgid & 0xFFFF, msgid >> 16)
    body = head + payload
    crc = mavlink.x25crc(body[1:] + bytes([layout.crc_extra])).crc
    return body + crc.to_bytes(2, "little")


@SETTINGS
@given(st.binary(max_size=300))
def test_random_bytes_raise_frame_error_only(data) -> None:
    try:
        messages.decode(data)
    except mavframe.FrameError:
        pass


@SETTINGS
@given(st.sampled_from(sorted(messages.LAYOUTS)), st.binary(max_size=255), st.binary(max_size=20))
def test_random_frames_with_valid_header_raise_frame_error_only(msgid, payload, tail) -> None:
    """Right STX, length and CRC, arbitrary payload: decodes to a message or raises FrameError, nothing else."""
    layout = messages.LAYOUTS[msgid]
    frame = _with_crc(layout, payload)
    try:
        out = messages.decode(frame)
    except mavframe.FrameError:
        # too long, or a well-formed message of the right id that is not ours (a DEBUG_FLOAT_ARRAY of another
        # name, a COMMAND_LONG other than INJECT_FAILURE or with non-finite numbers)
        assert len(payload) > layout.size or msgid in (mavlink.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY,
                                                       mavlink.MAVLINK_MSG_ID_COMMAND_LONG)  # fmt: skip
    else:
        assert len(payload) <= layout.size
        assert type(out).__name__ in {"HilSensor", "HilGps", "Odometry", "ActuatorControls", "ControllerState",
                                      "InjectFailure"}  # fmt: skip
    # with garbage appended or the STX replaced it never decodes
    if tail:
        assert_frame_error(frame + tail)
    assert_frame_error(b"\x00" + frame[1:])


@SETTINGS
@given(any_message, st.integers(min_value=0, max_value=1000), st.integers(min_value=0, max_value=255))
def test_random_single_byte_corruption_of_random_messages(msg, index, xor) -> None:
    frame = bytearray(messages.encode(msg))
    index %= len(frame)
    if xor == 0:
        assert messages.decode(bytes(frame)) is not None
        return
    frame[index] ^= xor
    assert_frame_error(bytes(frame))


# --- delivered(): the payload without the framing -------------------------------------------------------------

anything = st.floats(allow_nan=True, allow_infinity=True)
wild_state = st.builds(ControllerState, time_usec, st.tuples(*([anything] * messages.STATE_SIZE)))
wild_sensor = st.builds(HilSensor, time_usec, st.tuples(anything, anything, anything), vec3, vec3, anything, real,
                        real, st.integers(0, 0x1FFF))  # fmt: skip
wild_odometry = st.builds(Odometry, time_usec, vec3, st.tuples(anything, real, real, real), vec3,
                          st.tuples(real, anything, real))  # fmt: skip


def _bits(msg) -> bytes:
    """Every field's exact bits (NaN included), for comparing messages."""
    import pickle

    return pickle.dumps(msg)


@given(st.one_of(any_message, wild_state, wild_sensor, wild_odometry))
@SETTINGS
def test_delivered_is_exactly_decode_of_encode(msg) -> None:
    try:
        want = messages.decode(messages.encode(msg))
    except (OverflowError, struct.error) as exc:  # a float beyond float32's range: the same error either way
        with pytest.raises(type(exc)):
            messages.delivered(msg)
        return
    out = messages.delivered(msg)
    assert type(out) is type(msg)
    assert _bits(out) == _bits(want)


def test_head_structs_cut_arrays_not_strings() -> None:
    layout = messages.LAYOUTS[mavlink.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY]
    assert layout.head(4).format == "<1Q1H10s1f"
    assert layout.head(61).size == layout.size
    with pytest.raises(ValueError):
        layout.head(62)
