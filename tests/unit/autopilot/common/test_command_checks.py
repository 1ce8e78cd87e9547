"""Unused parameter slots of commands and mission items, answered as PX4 answers them: the twelve checks PX4's
parameter-validation script makes, and the items ground stations send that must stay accepted."""

import math

import pytest

from autopilot.common.command_checks import (
    INT32_MAX,
    USED,
    command_unused_param,
    first_unused_set,
    invalid_param_result,
)
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.mission import MissionItem, validate

NAN = math.nan
LAT, LON, ALT = 473_977_420, 85_456_060, 50.0
GLOBAL, MISSION = m.MAV_FRAME_GLOBAL_INT, m.MAV_FRAME_MISSION


def _item(cmd, frame, p1=NAN, p2=NAN, p3=NAN, p4=NAN, x=INT32_MAX, y=INT32_MAX, z=0.0):
    return MissionItem(0, frame, cmd, 1, 1, p1, p2, p3, p4, x, y, z)


@pytest.mark.parametrize(
    "item, expected",
    [
        pytest.param(
            _item(m.MAV_CMD_NAV_WAYPOINT, GLOBAL, 0.0, 2.0, NAN, NAN, LAT, LON, ALT),
            m.MAV_MISSION_ACCEPTED,
            id="1-waypoint",
        ),
        pytest.param(
            _item(m.MAV_CMD_NAV_WAYPOINT, GLOBAL, 0.0, 2.0, 1.0, NAN, LAT, LON, ALT),
            m.MAV_MISSION_INVALID_PARAM3,
            id="2-waypoint-param3",
        ),
        pytest.param(
            _item(m.MAV_CMD_NAV_RETURN_TO_LAUNCH, GLOBAL, 1.0, NAN, NAN, NAN, LAT, LON, ALT),
            m.MAV_MISSION_INVALID_PARAM1,
            id="3-rtl-param1",
        ),
        pytest.param(
            _item(m.MAV_CMD_NAV_RETURN_TO_LAUNCH, GLOBAL, NAN, NAN, NAN, NAN, LAT, LON, ALT),
            m.MAV_MISSION_ACCEPTED,
            id="4-rtl-nan-with-a-position",
        ),
        pytest.param(
            _item(m.MAV_CMD_NAV_DELAY, MISSION, 10.0, x=42, y=0, z=0.0), m.MAV_MISSION_INVALID_PARAM5_X, id="5-delay-x"
        ),
        pytest.param(_item(m.MAV_CMD_NAV_DELAY, MISSION, 10.0, x=0, y=0, z=0.0), m.MAV_MISSION_ACCEPTED, id="6-delay"),
        pytest.param(
            _item(m.MAV_CMD_NAV_TAKEOFF, GLOBAL, NAN, 5.0, NAN, NAN, LAT, LON, ALT),
            m.MAV_MISSION_INVALID_PARAM2,
            id="7-takeoff-param2",
        ),
    ],
)
def test_the_mission_checks_of_px4s_validation_script(item, expected):
    assert validate(item) == expected


@pytest.mark.parametrize(
    "params, denied",
    [
        pytest.param((m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0), 0, id="8-disarm"),
        pytest.param((m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 1.0, 0, 0, 0, 0), 3, id="9-disarm-param3"),
        pytest.param((m.MAV_CMD_NAV_RETURN_TO_LAUNCH, 1.0, 0, 0, 0, 0, 0, 0), 1, id="10-rtl-param1"),
        pytest.param((m.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0, 0, 0), 0, id="11-rtl"),
        pytest.param((m.MAV_CMD_NAV_WAYPOINT, 0, 2.0, 1.0, 0, 0, 0, 0), 3, id="12-waypoint-param3"),
    ],
)
def test_the_command_checks_of_px4s_validation_script(params, denied):
    assert command_unused_param(params[0], params[1:]) == denied


@pytest.mark.parametrize(
    "params",
    [
        (m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 21196.0, NAN, NAN, NAN, NAN, NAN),  # forced arm, unset as NaN (MAVSDK)
        (m.MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN, NAN, NAN, NAN, NAN, NAN, NAN),
        (m.MAV_CMD_NAV_TAKEOFF, -1.0, 0, 0, NAN, NAN, NAN, 10.0),  # QGC's take-off: pitch -1, not checked
        (m.MAV_CMD_DO_REPOSITION, -1.0, 1.0, 0, NAN, 47.4, 8.5, 500.0),  # not in the table
    ],
)
def test_commands_clients_send_are_not_denied(params):
    assert command_unused_param(params[0], params[1:]) == 0


def test_command_int_xy_unset_is_zero_or_int32_max():
    cmd = m.MAV_CMD_COMPONENT_ARM_DISARM
    assert command_unused_param(cmd, (1.0, 0, 0, 0, INT32_MAX, INT32_MAX, NAN), int_xy=True) == 0
    assert command_unused_param(cmd, (1.0, 0, 0, 0, 0, 5, 0.0), int_xy=True) == 6
    assert command_unused_param(cmd, (1.0, 0, 0, 0, 0, 0, 2.0), int_xy=True) == 7


def test_slots_5_to_7_are_a_position_outside_frame_mission():
    arm = _item(m.MAV_CMD_COMPONENT_ARM_DISARM, m.MAV_FRAME_GLOBAL_RELATIVE_ALT, 1.0, 0.0, 0.0, 0.0, z=NAN)
    assert first_unused_set(arm.command, (arm.param1, arm.param2, arm.param3, arm.param4)) == 0
    delay = _item(m.MAV_CMD_NAV_DELAY, MISSION, 5.0, 0.0, 0.0, 0.0, x=0, y=0, z=3.0)
    assert validate(delay) == m.MAV_MISSION_INVALID_PARAM7


def test_items_qgc_and_the_suite_upload_stay_accepted():
    # QGC's simple waypoint and land items, the suite's raw take-off, DO_JUMP and DO_SET_ACTUATOR items
    assert validate(_item(m.MAV_CMD_NAV_WAYPOINT, GLOBAL, 0.0, 0.0, 0.0, NAN, LAT, LON, ALT)) == 0
    assert validate(_item(m.MAV_CMD_NAV_LAND, GLOBAL, 0.0, 0.0, 0.0, NAN, LAT, LON, 0.0)) == 0
    assert (
        validate(_item(m.MAV_CMD_NAV_TAKEOFF, m.MAV_FRAME_GLOBAL_RELATIVE_ALT, 0.0, 0.0, 0.0, 0.0, LAT, LON, 5.0)) == 0
    )
    assert validate(_item(m.MAV_CMD_DO_JUMP, MISSION, 1.0, 3.0, 0.0, 0.0, x=0, y=0, z=0.0)) == 0


def test_invalid_param_result_numbers():
    assert [invalid_param_result(n) for n in range(1, 8)] == list(range(6, 13))


def test_unlisted_commands_are_never_refused_here():
    assert m.MAV_CMD_IMAGE_START_CAPTURE not in USED
    assert first_unused_set(m.MAV_CMD_IMAGE_START_CAPTURE, (1.0, 2.0, 3.0, 4.0), (5, 6, 7.0)) == 0
