"""The mission items MAVSDK's mission plugin and QGC send to a PX4 multicopter (docs/px4-compatibility.md §2.5):
validation at upload, conversion to guidance waypoints, and a mission flown in-process with NAV_DELAY, a camera item
and DO_JUMP (timing and the MISSION_ITEM_REACHED sequence)."""

import math

import pytest

from autopilot.commander import Commander
from autopilot.common.command_checks import USED
from autopilot.common.geo import DEFAULT_HOME
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.mission import MissionItem, validate, validate_sequence
from autopilot.common.modes import Mode
from autopilot.control.guidance import ACTION, JUMP, LAND, WAYPOINT, Waypoint, WaypointGuidance
from autopilot.flight_controller import FlightControllerConfig
from autopilot.mission import to_waypoints
from tests.support.harness import Harness

MISSION_FRAME, LOCAL = m.MAV_FRAME_MISSION, m.MAV_FRAME_LOCAL_NED


def _item(seq, command, frame=MISSION_FRAME, p1=0.0, p2=0.0, p3=0.0, p4=math.nan, x=0, y=0, z=0.0):
    return MissionItem(seq, frame, command, 0, 1, p1, p2, p3, p4, x, y, z)


def _at(seq, command, n, e, down, **kw):
    return _item(seq, command, LOCAL, x=round(n * 1e4), y=round(e * 1e4), z=down, **kw)


# --- validation (PX4's mavlink_mission.cpp) -------------------------------------------------------------------------

ACCEPTED_WITHOUT_POSITION = [
    m.MAV_CMD_NAV_DELAY,
    m.MAV_CMD_DO_CHANGE_SPEED,
    m.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
    m.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
    m.MAV_CMD_IMAGE_START_CAPTURE,
    m.MAV_CMD_IMAGE_STOP_CAPTURE,
    m.MAV_CMD_VIDEO_START_CAPTURE,
    m.MAV_CMD_VIDEO_STOP_CAPTURE,
    m.MAV_CMD_DO_SET_CAM_TRIGG_DIST,
    m.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    m.MAV_CMD_DO_VTOL_TRANSITION,
    m.MAV_CMD_DO_SET_ROI_NONE,
    m.MAV_CMD_DO_JUMP,
]


@pytest.mark.parametrize("command", ACCEPTED_WITHOUT_POSITION)
def test_items_mavsdk_and_qgc_send_in_frame_mission_are_accepted(command):
    # param1/param2 set where the command uses them, NaN where it does not (PX4 refuses a value there)
    used = USED.get(command)
    p1, p2 = (1.0 if used is None or used.p1_4 & bit else math.nan for bit in (1, 2))
    assert validate(_item(0, command, p1=p1, p2=p2)) == m.MAV_MISSION_ACCEPTED


@pytest.mark.parametrize(
    "command",
    [
        m.MAV_CMD_NAV_WAYPOINT,
        m.MAV_CMD_NAV_LOITER_UNLIM,
        m.MAV_CMD_NAV_LOITER_TIME,
        m.MAV_CMD_NAV_LAND,
        m.MAV_CMD_NAV_TAKEOFF,
        m.MAV_CMD_DO_SET_ROI_LOCATION,
    ],
)
def test_position_items_are_accepted_in_a_position_frame_only(command):
    assert validate(_at(0, command, 1.0, 2.0, -3.0)) == m.MAV_MISSION_ACCEPTED
    assert validate(_item(0, command, frame=MISSION_FRAME, z=3.0)) == m.MAV_MISSION_UNSUPPORTED_FRAME


@pytest.mark.parametrize("command", [m.MAV_CMD_NAV_LOITER_TURNS, m.MAV_CMD_NAV_LOITER_TO_ALT, m.MAV_CMD_DO_SET_HOME])
def test_what_is_not_flown_is_unsupported_as_on_px4_or_here(command):
    assert validate(_at(0, command, 1.0, 2.0, -3.0, p1=1.0)) == m.MAV_MISSION_UNSUPPORTED


@pytest.mark.parametrize(
    ("item", "result"),
    [
        (_item(0, m.MAV_CMD_NAV_DELAY, p1=-1.0), m.MAV_MISSION_INVALID_PARAM1),  # time of day: not kept
        (_item(0, m.MAV_CMD_NAV_DELAY, p1=math.nan), m.MAV_MISSION_INVALID_PARAM1),
        (_item(0, m.MAV_CMD_DO_JUMP, p1=1.5, p2=1.0), m.MAV_MISSION_INVALID_PARAM1),
        (_item(0, m.MAV_CMD_DO_JUMP, p1=1.0, p2=-1.0), m.MAV_MISSION_INVALID_PARAM2),
    ],
)
def test_bad_parameters_are_refused_with_the_parameter(item, result):
    assert validate(item) == result


def test_a_jump_to_nowhere_or_to_itself_is_an_invalid_mission():
    wp = _at(0, m.MAV_CMD_NAV_WAYPOINT, 1.0, 0.0, -2.0)
    assert validate_sequence([wp, _item(1, m.MAV_CMD_DO_JUMP, p1=0.0, p2=2.0)])[0] == m.MAV_MISSION_ACCEPTED
    assert validate_sequence([wp, _item(1, m.MAV_CMD_DO_JUMP, p1=5.0, p2=2.0)])[0] == m.MAV_MISSION_INVALID
    assert validate_sequence([wp, _item(1, m.MAV_CMD_DO_JUMP, p1=1.0, p2=2.0)])[0] == m.MAV_MISSION_INVALID


# --- conversion --------------------------------------------------------------------------------------------------


def _convert(items):
    return to_waypoints(items, DEFAULT_HOME, (0.0, 0.0, 0.0))


def test_nav_delay_waits_where_the_vehicle_is_and_loiter_unlim_holds_for_ever():
    wps = _convert(
        [
            _at(0, m.MAV_CMD_NAV_WAYPOINT, 3.0, 0.0, -2.0),
            _item(1, m.MAV_CMD_NAV_DELAY, p1=4.0),
            _at(2, m.MAV_CMD_NAV_LOITER_UNLIM, 3.0, 3.0, -2.0),
        ]
    )
    assert wps[1].position == (3.0, 0.0, -2.0) and wps[1].hold_time == 4.0 and wps[1].kind == WAYPOINT
    assert wps[1].acceptance_radius == math.inf  # reached at once, wherever the previous item left the vehicle
    assert wps[2].position == (3.0, 3.0, -2.0) and wps[2].hold_time == math.inf


def test_payload_and_vtol_items_pass_at_once_with_an_honest_note():
    wps = _convert(
        [
            _at(0, m.MAV_CMD_NAV_WAYPOINT, 3.0, 0.0, -2.0),
            _item(1, m.MAV_CMD_IMAGE_START_CAPTURE),
            _item(2, m.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, p1=-45.0),
            _item(3, m.MAV_CMD_DO_VTOL_TRANSITION, p1=3.0),
        ]
    )
    assert [w.kind for w in wps] == [WAYPOINT, ACTION, ACTION, ACTION]
    assert wps[1].note == "item 1: no payload, image capture skipped" and wps[1].position == (3.0, 0.0, -2.0)
    assert "gimbal" in wps[2].note and wps[3].note == "item 3: not a VTOL, transition skipped"


def test_do_jump_points_at_the_first_waypoint_of_its_target_item():
    wps = _convert(
        [
            _at(0, m.MAV_CMD_NAV_WAYPOINT, 1.0, 0.0, -2.0),
            _at(1, m.MAV_CMD_NAV_LAND, 2.0, 0.0, 0.0),
            _item(2, m.MAV_CMD_DO_JUMP, p1=1.0, p2=3.0),
        ]
    )
    assert [w.kind for w in wps] == [WAYPOINT, WAYPOINT, LAND, JUMP]  # LAND flies over the point first
    assert wps[3].jump_to == 1 and wps[3].repeat == 3 and wps[3].seq == 2


def test_roi_location_is_faced_by_nan_yaw_items_until_roi_none():
    items = [
        _at(0, m.MAV_CMD_DO_SET_ROI_LOCATION, 0.0, 10.0, -2.0),
        _at(1, m.MAV_CMD_NAV_WAYPOINT, 5.0, 0.0, -2.0),
        _item(2, m.MAV_CMD_DO_SET_ROI_NONE),
        _at(3, m.MAV_CMD_NAV_WAYPOINT, 5.0, 5.0, -2.0),
    ]
    wps = _convert(items)
    com = Commander(FlightControllerConfig, WaypointGuidance(()))
    com.load_mission(wps, 0, True, None, 0.0)
    com.arm((0.0, 0.0, -2.0), 0.0)
    com.set_mode(Mode.MISSION, (0.0, 0.0, -2.0), 0.0)
    com.setpoint(0.0, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), 0.0)  # passes the ROI item
    sp = com.setpoint(0.01, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), 0.0)
    assert math.isclose(sp.yaw, math.pi / 2)  # the ROI is due east, the waypoint north
    com.setpoint(0.02, (5.0, 0.0, -2.0), (0.0, 0.0, 0.0), math.pi / 2)  # waypoint 1 reached
    com.setpoint(0.03, (5.0, 0.0, -2.0), (0.0, 0.0, 0.0), math.pi / 2)  # ROI_NONE passed
    sp = com.setpoint(0.04, (5.0, 0.0, -2.0), (0.0, 0.0, 0.0), math.pi / 2)
    assert math.isclose(sp.yaw, math.pi / 2)  # faces the next waypoint (MPC_YAW_MODE 0), east again
    sp = com.setpoint(0.05, (5.0, 3.0, -2.0), (0.0, 0.0, 0.0), math.pi / 2)
    assert math.isclose(sp.yaw, math.pi / 2)


def test_nan_yaw_faces_the_waypoint_flown_to_and_keeps_it_close_by():
    wp = Waypoint((0.0, -10.0, -2.0), math.nan)
    com = Commander(FlightControllerConfig, WaypointGuidance((wp,)))
    com.arm((0.0, 0.0, -2.0), 0.3)
    com.set_mode(Mode.MISSION, (0.0, 0.0, -2.0), 0.3)
    assert math.isclose(com.setpoint(0.0, (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), 0.3).yaw, -math.pi / 2)
    assert math.isclose(com.setpoint(0.01, (0.0, -9.5, -2.0), (0.0, 0.0, 0.0), 0.3).yaw, -math.pi / 2)


def test_loiter_unlim_holds_until_the_mission_is_moved_on():
    wps = _convert([_at(0, m.MAV_CMD_NAV_LOITER_UNLIM, 0.0, 0.0, -2.0), _at(1, m.MAV_CMD_NAV_WAYPOINT, 1.0, 0.0, -2.0)])
    g = WaypointGuidance(wps)
    assert all(g.update((0.0, 0.0, -2.0), 0.0, t) is None for t in range(0, 3600, 60))
    g.restart(wps, 1, keep_jumps=True)  # DO_SET_MISSION_CURRENT 1
    assert g.update((1.0, 0.0, -2.0), 0.0, 4000.0) == 1


def test_do_jump_repeats_its_count_then_goes_on_and_a_new_mission_resets_it():
    wps = (
        Waypoint((0.0, 0.0, -2.0), math.nan, seq=0),
        Waypoint((1.0, 0.0, -2.0), math.nan, seq=1),
        Waypoint((1.0, 0.0, -2.0), math.nan, kind=JUMP, seq=2, jump_to=0, repeat=2),
        Waypoint((2.0, 0.0, -2.0), math.nan, seq=3),
    )
    g = WaypointGuidance(wps)
    done = []
    for k in range(20):
        assert g.target is not None
        i = g.update(g.target.position, 0.0, float(k))
        if i is not None:
            done.append(wps[i].seq)
    assert done == [0, 1, 0, 1, 0, 1, 3]  # 1 + 2 repeats; the jump itself is never reported
    g.restart(wps, 0)
    assert g.jumps == {}


# --- flown --------------------------------------------------------------------------------------------------------


def test_a_mission_with_nav_delay_a_camera_item_and_do_jump_is_flown_as_px4_flies_it():
    items = [
        _at(0, m.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, -2.0),
        _at(1, m.MAV_CMD_NAV_WAYPOINT, 2.0, 0.0, -2.0),
        _item(2, m.MAV_CMD_NAV_DELAY, p1=2.0),
        _item(3, m.MAV_CMD_IMAGE_START_CAPTURE, p3=1.0),
        _at(4, m.MAV_CMD_NAV_WAYPOINT, 2.0, 2.0, -2.0),
        _item(5, m.MAV_CMD_DO_JUMP, p1=1.0, p2=1.0),
        _at(6, m.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, -2.0),
    ]
    assert all(validate(it) == m.MAV_MISSION_ACCEPTED for it in items)
    assert validate_sequence(items)[0] == m.MAV_MISSION_ACCEPTED
    h = Harness()
    h.fc.load_mission(to_waypoints(items, h.fc.home, h.fc.position()), 0)
    assert h.fc.arm()[0] and h.fc.set_mode(Mode.MISSION)[0]
    times: list[tuple[int, float]] = []
    while not h.fc.guidance.finished:
        n = len(h.reached)
        h.step(0.01)
        times += [(seq, h.fc.time) for seq in h.reached[n:]]
        assert h.fc.time < 90.0, (h.reached, h.fc.mode)
    assert [seq for seq, _ in times] == [0, 1, 2, 3, 4, 1, 2, 3, 4, 6]
    at = [t for _, t in times]
    assert 2.0 <= at[2] - at[1] < 2.1 and 2.0 <= at[6] - at[5] < 2.1  # NAV_DELAY held 2 s, both times
    assert at[3] - at[2] < 0.05  # the camera item passes at once
    assert h.events.count("item 3: no payload, image capture skipped") == 1  # said once, though flown twice
    assert h.fc.mode is Mode.MISSION and abs(h.altitude - 2.0) < 0.3


# --- COMPONENT_ARM_DISARM as a mission item (PX4 accepts it in any frame) -----------------------------------------


def test_arm_disarm_items_are_accepted_in_mission_and_global_frames_with_px4s_unused_parameters_refused():
    unset = 2**31 - 1
    # PX4's test_mission_global_frame_arm_disarm
    glob = _item(
        1, m.MAV_CMD_COMPONENT_ARM_DISARM, m.MAV_FRAME_GLOBAL_RELATIVE_ALT, p1=1.0, p4=0.0, x=unset, y=unset, z=math.nan
    )
    assert validate(glob) == m.MAV_MISSION_ACCEPTED
    assert validate(_item(0, m.MAV_CMD_COMPONENT_ARM_DISARM, p1=0.0)) == m.MAV_MISSION_ACCEPTED
    assert validate(_item(0, m.MAV_CMD_COMPONENT_ARM_DISARM, p1=1.0, p3=1.0)) == m.MAV_MISSION_INVALID_PARAM3
    assert validate(_item(0, m.MAV_CMD_COMPONENT_ARM_DISARM, p1=0.5)) == m.MAV_MISSION_INVALID_PARAM1


def _disarm_mission(first):
    h = Harness()
    items = [first, _item(1, m.MAV_CMD_COMPONENT_ARM_DISARM, p1=0.0), _at(2, m.MAV_CMD_NAV_WAYPOINT, 3.0, 0.0, -4.0)]
    assert all(validate(it) == m.MAV_MISSION_ACCEPTED for it in items)
    h.fc.load_mission(to_waypoints(items, h.fc.home, h.fc.position()), 0)
    assert h.fc.arm()[0] and h.fc.set_mode(Mode.MISSION)[0]
    return h


def test_a_disarm_item_disarms_a_vehicle_on_the_ground_and_is_refused_in_the_air():
    h = _disarm_mission(_item(0, m.MAV_CMD_COMPONENT_ARM_DISARM, p1=1.0))  # arming an armed vehicle: nothing
    for _ in range(100):
        h.step(0.01)
    assert not h.fc.armed and "disarmed by mission item" in h.events
    h = _disarm_mission(_at(0, m.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, -4.0))
    while 1 not in h.reached:
        h.step(0.01)
        assert h.fc.time < 30.0
    for _ in range(300):
        h.step(0.01)
    assert h.fc.armed and abs(h.altitude - 4.0) < 0.5  # PX4's commander: no disarm in the air without force
    assert any("disarming refused: in the air" in text for _, text in h.alerts) and h.fc.mode is Mode.MISSION
