"""The command service in-process, through the port only: ACKs, refusals with their reason, replies after the ACK."""

import math

import pytest

from autopilot.common.command_checks import INT32_MAX
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import Mode
from autopilot.mavlink.commands import CommandService, Result
from tests.support.mavlink_fakes import Client, FakeSender, Rig

NAN = math.nan


def _long(cmd, *params, target=1):
    p = list(params) + [NAN] * (7 - len(params))
    return Client().msg("command_long", target, 1, cmd, 0, *p)


def _ack(link: FakeSender):
    (ack,) = link.sent("COMMAND_ACK")
    return ack


def test_arm_is_acknowledged_to_its_sender_with_the_sender_as_target():
    rig = Rig()
    svc = CommandService(rig.port)
    svc.handle(rig.link, _long(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    ack = _ack(rig.link)
    assert ack.command == m.MAV_CMD_COMPONENT_ARM_DISARM and ack.result == m.MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == (255, 190)
    assert rig.vehicle.armed and rig.vehicle.calls == [("arm", False)]


def test_refusal_carries_the_vehicles_reason_in_a_statustext():
    rig = Rig()
    rig.vehicle.allow = False
    CommandService(rig.port).handle(rig.link, _long(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    assert _ack(rig.link).result == m.MAV_RESULT_TEMPORARILY_REJECTED
    assert rig.said("arm refused: test")


def test_unknown_command_is_unsupported_and_changes_nothing():
    rig = Rig()
    CommandService(rig.port).handle(rig.link, _long(m.MAV_CMD_DO_SET_SERVO, 1, 1500))
    assert _ack(rig.link).result == m.MAV_RESULT_UNSUPPORTED
    assert rig.vehicle.calls == [] and rig.texts == []


def test_set_mode_decodes_px4_custom_modes_and_refuses_others():
    rig = Rig()
    svc = CommandService(rig.port)
    main, sub = Mode.MISSION.value
    svc.handle(rig.link, _long(m.MAV_CMD_DO_SET_MODE, m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub))
    assert _ack(rig.link).result == m.MAV_RESULT_ACCEPTED and rig.vehicle.mode is Mode.MISSION
    svc.handle(rig.link, _long(m.MAV_CMD_DO_SET_MODE, 0, main, sub))
    assert _ack(rig.link).result == m.MAV_RESULT_DENIED and rig.said("only PX4 custom modes")


def test_takeoff_reads_amsl_or_above_home_and_refuses_out_of_range():
    rig = Rig()
    rig.vehicle.armed = True
    svc = CommandService(rig.port)
    svc.handle(rig.link, _long(m.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, rig.vehicle.home.alt + 4.0))
    assert _ack(rig.link).result == m.MAV_RESULT_ACCEPTED
    assert ("takeoff_altitude", pytest.approx(4.0)) in rig.vehicle.calls and rig.vehicle.mode is Mode.TAKEOFF
    svc.handle(rig.link, _long(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0.2))
    assert _ack(rig.link).result == m.MAV_RESULT_DENIED and rig.said("out of 0.5-100 m")


def test_autopilot_version_goes_out_after_the_ack():
    rig = Rig()
    CommandService(rig.port).handle(rig.link, _long(m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    kinds = [x.get_type() for x in rig.link.sent()]
    assert kinds == ["COMMAND_ACK", "AUTOPILOT_VERSION"]


def test_set_message_interval_goes_to_the_senders_link():
    rig = Rig()
    CommandService(rig.port).handle(rig.link, _long(m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_ATTITUDE, 20000))
    assert _ack(rig.link).result == m.MAV_RESULT_ACCEPTED and rig.link.intervals == {m.MAVLINK_MSG_ID_ATTITUDE: 20000}


def test_other_services_register_their_commands_once():
    rig = Rig()
    svc = CommandService(rig.port)
    svc.register(m.MAV_CMD_DO_SET_SERVO, lambda port, link, c: Result(m.MAV_RESULT_IN_PROGRESS))
    svc.handle(rig.link, _long(m.MAV_CMD_DO_SET_SERVO, 1, 1500))
    assert _ack(rig.link).result == m.MAV_RESULT_IN_PROGRESS
    with pytest.raises(ValueError, match="already has a handler"):
        svc.register(m.MAV_CMD_COMPONENT_ARM_DISARM, lambda port, link, c: Result(0))


@pytest.mark.parametrize(
    "cmd, params, slot",
    [
        (m.MAV_CMD_COMPONENT_ARM_DISARM, (0.0, 0.0, 1.0), 3),  # arm/disarm uses param1 and param2 only
        (m.MAV_CMD_NAV_RETURN_TO_LAUNCH, (1.0,), 1),  # return uses none
        (m.MAV_CMD_NAV_WAYPOINT, (0.0, 2.0, 1.0, 0.0), 3),  # no pass radius; DENIED although not flown as a command
    ],
)
def test_a_value_in_a_parameter_px4_does_not_use_is_denied_and_changes_nothing(cmd, params, slot):
    rig = Rig()
    CommandService(rig.port).handle(rig.link, _long(cmd, *params))
    assert _ack(rig.link).result == m.MAV_RESULT_DENIED
    assert rig.vehicle.calls == [] and rig.said(f"param{slot} is not used")


def test_unset_parameters_nan_zero_or_int32_max_in_command_int_x_y_are_accepted():
    rig = Rig()
    svc = CommandService(rig.port)
    svc.handle(rig.link, _long(m.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, 0, 0, 0, 0, 0))
    assert _ack(rig.link).result == m.MAV_RESULT_ACCEPTED
    unset = Client().msg(
        "command_int", 1, 1, 0, m.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, NAN, NAN, NAN, NAN, INT32_MAX, INT32_MAX, NAN
    )
    svc.handle(rig.link, unset)
    assert _ack(rig.link).result == m.MAV_RESULT_ACCEPTED
    x_set = Client().msg(
        "command_int", 1, 1, 0, m.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 0, NAN, NAN, NAN, NAN, 42, INT32_MAX, NAN
    )
    svc.handle(rig.link, x_set)
    assert _ack(rig.link).result == m.MAV_RESULT_DENIED and rig.said("param5 is not used")


def test_an_imu_failure_without_param4_takes_the_vehicles_sys_fail_magnitude_and_drift_is_accepted():
    from autopilot.common.failures import Kind, Unit
    from autopilot.failure_params import FailureMagnitudes
    from autopilot.mavlink.commands import Command
    from autopilot.mavlink.failure_injection import inject_failure

    rig = Rig()
    for kind, expected in (
        (Kind.GARBAGE, FailureMagnitudes().accel_noise),
        (Kind.DRIFT, FailureMagnitudes().accel_drift),
    ):
        c = Command(m.MAV_CMD_INJECT_FAILURE, (float(Unit.ACCEL), float(kind), 1.0, 0.0, 0.0, 0.0, 0.0), False)
        assert inject_failure(rig.port, rig.link, c).result == m.MAV_RESULT_ACCEPTED
        assert rig.vehicle.failures[-1].kind is kind and rig.vehicle.failures[-1].value == expected
    c = Command(m.MAV_CMD_INJECT_FAILURE, (float(Unit.GYRO), float(Kind.WRONG), 1.0, 0.2, 0.0, 0.0, 0.0), False)
    assert inject_failure(rig.port, rig.link, c).result == m.MAV_RESULT_ACCEPTED
    assert rig.vehicle.failures[-1].value == 0.2  # param4 given: it wins


def test_an_accepted_failure_injection_is_acked_once_the_failure_shows_in_the_sensor_data():
    from autopilot.common.failures import Kind, Unit
    from autopilot.mavlink.commands import HOLD_LIMIT
    from autopilot.mavlink.failure_injection import inject_failure

    rig = Rig()
    rig.vehicle.in_force = False  # forwarded to the simulator, not yet in the samples the vehicle stepped
    svc = CommandService(rig.port)
    svc.register(m.MAV_CMD_INJECT_FAILURE, inject_failure)
    svc.handle(rig.link, _long(m.MAV_CMD_INJECT_FAILURE, float(Unit.GYRO), float(Kind.GARBAGE), 1.0))
    assert rig.vehicle.failures[-1].kind is Kind.GARBAGE  # in force where it lives at once
    svc.poll(rig.clock)
    assert rig.link.sent("COMMAND_ACK") == []
    rig.vehicle.in_force = True
    svc.poll(rig.clock)
    ack = _ack(rig.link)
    assert ack.command == m.MAV_CMD_INJECT_FAILURE and ack.result == m.MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == (255, 190)
    svc.poll(rig.clock)
    assert rig.link.sent("COMMAND_ACK") == []  # once

    # a simulation that stops stepping: answered after HOLD_LIMIT all the same; a refusal is never held
    rig.vehicle.in_force = False
    svc.handle(rig.link, _long(m.MAV_CMD_INJECT_FAILURE, float(Unit.GYRO), float(Kind.OK), 1.0))
    svc.poll(rig.clock + HOLD_LIMIT / 2)
    assert rig.link.sent("COMMAND_ACK") == []
    svc.poll(rig.clock + HOLD_LIMIT)
    assert _ack(rig.link).result == m.MAV_RESULT_ACCEPTED
    svc.handle(rig.link, _long(m.MAV_CMD_INJECT_FAILURE, float(Unit.AIRSPEED), float(Kind.OFF), 0.0))
    assert _ack(rig.link).result == m.MAV_RESULT_UNSUPPORTED
