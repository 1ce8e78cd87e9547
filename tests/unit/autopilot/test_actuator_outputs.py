"""PX4's actuator outputs: PWM_MAIN_FUNCn functions, DO_SET_ACTUATOR's actuator set (as a command and as a mission
item, PX4's test_mission_raw_items / test_command_int), and the PWM each output reports."""

import math
from dataclasses import replace

import pytest

from autopilot.actuator_outputs import PWM_DISARMED, UNSET, OutputParams, output_pwm, set_actuators
from autopilot.common.command_checks import INT32_MAX
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.mission import MissionItem, validate
from autopilot.common.modes import Mode
from autopilot.control.guidance import SET_ACTUATOR
from autopilot.mavlink.commands import CommandService
from autopilot.mission import to_waypoints
from tests.support.harness import Harness
from tests.support.mavlink_fakes import Client, Rig

QUAD = (101, 102, 103, 104, 305, 306, 0, 0)  # PX4's suite: outputs 5 and 6 on actuator sets 5 and 6
NAN = math.nan


def test_each_output_reports_its_functions_value_as_px4_sitls_pwm():
    values = set_actuators(UNSET, (NAN, NAN, NAN, NAN, 0.5, NAN))
    pwm = output_pwm(QUAD, (0.0, 0.5, 1.0, 0.25), True, values)
    assert pwm == [1000, 1500, 2000, 1250, 1750, PWM_DISARMED, 0, 0]  # 1000 + (0.5 + 1) / 2 * 1000 = 1750
    assert output_pwm(QUAD, (0.5,) * 4, False, values)[:6] == [PWM_DISARMED] * 6  # disarmed: every output
    assert output_pwm(QUAD, None, True, values)[:4] == [PWM_DISARMED] * 4  # before the first step


def test_set_actuators_keeps_what_is_nan_and_refuses_values_outside_minus_one_to_one():
    v = set_actuators(UNSET, (NAN, NAN, NAN, NAN, 0.5, NAN))
    v = set_actuators(v, (-1.0, NAN, NAN, NAN, NAN, NAN))
    assert v[0] == -1.0 and v[4] == 0.5 and math.isnan(v[5])
    with pytest.raises(ValueError, match="actuator 2"):
        set_actuators(v, (NAN, 1.5))


def _command_int(x, y, z=0.0):
    return Client().msg(
        "command_int", 1, 1, m.MAV_FRAME_MISSION, m.MAV_CMD_DO_SET_ACTUATOR, 0, 0, NAN, NAN, NAN, NAN, x, y, z
    )


def test_do_set_actuator_as_command_int_scales_x_and_y_and_int32_max_leaves_a_value_unchanged():
    rig = Rig()
    svc = CommandService(rig.port)
    svc.handle(rig.link, _command_int(5_000_000, INT32_MAX))
    (ack,) = rig.link.sent("COMMAND_ACK")
    assert ack.result == m.MAV_RESULT_ACCEPTED
    assert rig.vehicle.actuator_set[4] == 0.5 and math.isnan(rig.vehicle.actuator_set[5])
    for bad in (_command_int(20_000_000, INT32_MAX), _command_int(0, 0, 1.0)):  # 2.0; actuator set index 1
        svc.handle(rig.link, bad)
        (ack,) = rig.link.sent("COMMAND_ACK")
        assert ack.result == m.MAV_RESULT_DENIED
    assert rig.vehicle.actuator_set[4] == 0.5


def _item(seq, command, frame=m.MAV_FRAME_MISSION, p1=NAN, x=0, y=0, z=0.0):
    return MissionItem(seq, frame, command, 0, 1, p1, NAN, NAN, NAN, x, y, z)


def test_a_do_set_actuator_item_is_accepted_in_frame_mission_and_sets_the_outputs_when_passed():
    item = _item(1, m.MAV_CMD_DO_SET_ACTUATOR, x=5_000_000, y=INT32_MAX)  # PX4's test_mission_set_actuator_scaling
    assert validate(item) == m.MAV_MISSION_ACCEPTED
    assert validate(item._replace(x=15_000_000)) == m.MAV_MISSION_INVALID_PARAM5_X
    assert validate(item._replace(frame=m.MAV_FRAME_GLOBAL_RELATIVE_ALT)) == m.MAV_MISSION_UNSUPPORTED_FRAME
    h = Harness(configure=lambda c: replace(c, outputs=OutputParams(QUAD)))
    climb = MissionItem(0, m.MAV_FRAME_LOCAL_NED, m.MAV_CMD_NAV_TAKEOFF, 0, 1, NAN, NAN, NAN, NAN, 0, 0, -3.0)
    wps = to_waypoints([climb, item], h.fc.home, h.fc.position())
    assert wps[1].action == SET_ACTUATOR and wps[1].actuators[4] == 0.5 and math.isnan(wps[1].actuators[5])
    h.fc.load_mission(wps, 0)
    assert h.fc.arm()[0] and h.fc.set_mode(Mode.MISSION)[0]
    h.run_until(lambda: 1 in h.reached, 20.0)
    h.step(0.05)
    a = h.fc.last_actuators
    assert a is not None
    pwm = output_pwm(h.fc.config.outputs.functions, a.motors, a.armed, h.fc.actuator_set)
    assert pwm[4] == 1750 and pwm[5] == PWM_DISARMED and all(1000 < p < 2000 for p in pwm[:4])
