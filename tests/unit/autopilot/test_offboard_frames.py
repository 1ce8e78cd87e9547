"""Offboard frames and yaw rate as PX4 takes them (docs/px4-compatibility.md §3.2): the service with a fake vehicle,
then flights in-process on the real plant and flight controller in lockstep."""

import math

import pytest

from autopilot.commander import OffboardTarget
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import Mode
from autopilot.common.rotations import yaw_from_quat
from autopilot.mavlink.offboard_service import OffboardService, attitude_target, position_target
from tests.support.harness import Harness
from tests.support.mavlink_fakes import Client, Rig

GCS = Client()
VEL_YAWRATE = 1479  # MAVSDK's set_velocity_body: velocity and yaw rate used
VEL_YAW = 2503  # MAVSDK's set_velocity_ned: velocity and yaw used
POS_YAW = 2552  # MAVSDK's set_position_ned


def _sp(frame, mask, pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), yaw=0.0, yaw_rate=0.0):
    return GCS.msg("set_position_target_local_ned", 0, 1, 1, frame, mask, *pos, *vel, 0, 0, 0, yaw, yaw_rate)


def _refused(msg, rig=None):
    rig = rig or Rig()
    OffboardService(rig.port).handle(rig.link, msg)
    return rig.vehicle.offboard is None, rig


def test_local_ned_is_unchanged_and_body_ned_velocity_is_marked_for_the_yaw_turn():
    t = position_target(_sp(m.MAV_FRAME_LOCAL_NED, POS_YAW, pos=(1.0, 2.0, -3.0), yaw=0.5))
    assert (t.position, t.yaw, t.yaw_rate, t.body, t.offset) == ((1.0, 2.0, -3.0), 0.5, None, False, False)
    t = position_target(_sp(m.MAV_FRAME_BODY_NED, VEL_YAWRATE, vel=(1.0, 0.0, 0.0), yaw_rate=0.25))
    assert (t.position, t.velocity, t.yaw, t.yaw_rate) == (None, (1.0, 0.0, 0.0), None, 0.25)
    assert t.body and not t.offset


@pytest.mark.parametrize(
    ("frame", "body"), [(m.MAV_FRAME_LOCAL_OFFSET_NED, False), (m.MAV_FRAME_BODY_OFFSET_NED, True)]
)
def test_offset_frames_are_relative_to_the_vehicle(frame, body):
    t = position_target(_sp(frame, POS_YAW, pos=(1.0, 0.0, -1.0), yaw=0.0))
    assert t.offset and t.body is body and t.position == (1.0, 0.0, -1.0)


@pytest.mark.parametrize(
    ("msg", "why"),
    [
        (_sp(m.MAV_FRAME_BODY_FRD, VEL_YAWRATE), "frame 12 unsupported"),
        (_sp(m.MAV_FRAME_LOCAL_FRD, VEL_YAWRATE), "frame 20 unsupported"),
        (_sp(m.MAV_FRAME_GLOBAL_INT, VEL_YAWRATE), "frame 5 unsupported"),
        (_sp(m.MAV_FRAME_BODY_NED, POS_YAW, pos=(1.0, 0.0, 0.0)), "frame 8 takes no position"),
        (_sp(m.MAV_FRAME_LOCAL_NED, VEL_YAWRATE, yaw_rate=math.nan), "yaw rate NaN"),
        (_sp(m.MAV_FRAME_LOCAL_NED, VEL_YAWRATE, yaw_rate=25.0), "beyond 20 rad/s"),
        (_sp(m.MAV_FRAME_LOCAL_NED, 0b000111000111, yaw=1.0, yaw_rate=0.5), "yaw and a yaw rate"),
    ],
)
def test_a_frame_or_field_that_cannot_be_honoured_is_refused_with_a_reason(msg, why):
    refused, rig = _refused(msg)
    assert refused and rig.said(why)


def test_yaw_given_with_a_zero_yaw_rate_is_exactly_a_yaw_target():
    t = position_target(_sp(m.MAV_FRAME_LOCAL_NED, 0b000111000111, yaw=1.0, yaw_rate=0.0))
    assert t.yaw == 1.0 and t.yaw_rate is None


def test_attitude_ignored_keeps_the_body_yaw_rate():
    msg = GCS.msg("set_attitude_target", 0, 1, 1, 128 | 1 | 2, [1.0, 0.0, 0.0, 0.0], 0, 0, 0.375, 0.5)
    t = attitude_target(msg)
    assert t.attitude is None and t.rates == (0.0, 0.0, 0.375) and t.thrust == 0.5


# --- in-process flights --------------------------------------------------------------------------------------------


def _hovering():
    h = Harness()
    h.fc.arm()
    assert h.fc.set_mode(Mode.TAKEOFF)[0]
    h.run_until(lambda: h.fc.mode is Mode.HOLD, 20.0)
    h.step(1.0)
    return h


def _yaw(h):
    return yaw_from_quat(h.fc.state.q)


def _offboard(h, target):
    h.fc.set_offboard(target)
    if h.fc.mode is not Mode.OFFBOARD:
        assert h.fc.set_mode(Mode.OFFBOARD)[0]


def test_a_yaw_rate_turns_the_vehicle_at_that_rate_then_body_x_is_the_new_nose():
    h = _hovering()
    rate = 0.5
    _offboard(h, position_target(_sp(m.MAV_FRAME_BODY_NED, VEL_YAWRATE, yaw_rate=rate)))
    h.step(1.0)  # the reference model catches up with the ramp
    y0, turned = _yaw(h), 0.0
    for _ in range(20):  # 2 s, unwrapped
        prev = _yaw(h)
        h.step(0.1)
        turned += math.remainder(_yaw(h) - prev, 2 * math.pi)
    assert abs(turned / 2.0 - rate) < 0.05 * rate, turned
    assert abs(math.remainder(_yaw(h) - y0, 2 * math.pi)) > 0.5
    # stop turning, then 1 m/s along body x: the vehicle moves along its nose, not north
    _offboard(h, position_target(_sp(m.MAV_FRAME_BODY_NED, VEL_YAWRATE)))
    h.step(1.0)
    psi = _yaw(h)
    _offboard(h, position_target(_sp(m.MAV_FRAME_BODY_NED, VEL_YAWRATE, vel=(1.0, 0.0, 0.0))))
    h.step(1.5)
    p0 = h.fc.state.position
    h.step(2.0)
    p1 = h.fc.state.position
    dn, de = p1[0] - p0[0], p1[1] - p0[1]
    assert math.hypot(dn, de) > 1.5
    assert abs(math.remainder(math.atan2(de, dn) - psi, 2 * math.pi)) < math.radians(10)
    assert abs(p1[2] - p0[2]) < 0.2  # vz 0 in BODY_NED keeps the altitude


def test_body_offset_position_is_taken_from_where_the_vehicle_is_turned_by_its_yaw():
    h = _hovering()
    _offboard(h, OffboardTarget(position=None, velocity=(0.0, 0.0, 0.0), yaw=math.pi / 2))
    h.run_until(lambda: abs(math.remainder(_yaw(h) - math.pi / 2, 2 * math.pi)) < 0.05, 10.0)
    h.step(1.0)
    start = h.fc.state.position
    _offboard(h, position_target(_sp(m.MAV_FRAME_BODY_OFFSET_NED, POS_YAW, pos=(2.0, 0.0, 0.0), yaw=math.pi / 2)))
    h.step(8.0)
    end = h.fc.state.position
    assert abs(end[0] - start[0]) < 0.3 and abs(end[1] - start[1] - 2.0) < 0.3  # 2 m east: the nose points east


def test_attitude_ignored_body_yaw_rate_turns_at_that_rate():
    h = _hovering()
    msg = GCS.msg("set_attitude_target", 0, 1, 1, 128 | 1 | 2, [1.0, 0.0, 0.0, 0.0], 0, 0, 0.4, 0.527)
    _offboard(h, attitude_target(msg))
    h.step(1.0)
    turned = 0.0
    for _ in range(20):
        prev = _yaw(h)
        h.step(0.1)
        turned += math.remainder(_yaw(h) - prev, 2 * math.pi)
    assert abs(turned / 2.0 - 0.4) < 0.04, turned
