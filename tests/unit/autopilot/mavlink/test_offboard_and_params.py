"""Offboard, parameter and ground-station-link services in-process, through the port only."""

import dataclasses
import math

import pytest

from autopilot.common.fields import param_from_wire, param_to_wire, text
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import LandedState, Mode
from autopilot.failsafe import FailsafeParams, Failsafes, Link, VehicleView
from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.mavlink.gcs_link import GcsLinkService
from autopilot.mavlink.offboard_service import OffboardService
from autopilot.mavlink.params_service import PER_POLL, ParamService
from autopilot.params import ParamStore
from tests.support.mavlink_fakes import Client, FakeSender, Rig

GCS = Client()


def _attitude(q=(1.0, 0.0, 0.0, 0.0), thrust=0.5, mask=0b00000111):
    return GCS.msg("set_attitude_target", 0, 1, 1, mask, list(q), 0, 0, 0, thrust)


def test_a_valid_attitude_setpoint_becomes_the_offboard_target():
    rig = Rig()
    svc = OffboardService(rig.port)
    svc.handle(rig.link, _attitude(q=(0.0, 0.0, 0.0, 1.0001)))
    assert rig.vehicle.offboard is not None and rig.vehicle.offboard.thrust == 0.5
    assert math.isclose(sum(c * c for c in rig.vehicle.offboard.attitude), 1.0)


def test_an_invalid_setpoint_is_refused_with_a_reason_and_does_not_count_as_a_stream():
    rig = Rig()
    svc = OffboardService(rig.port)
    svc.handle(rig.link, _attitude(q=(math.nan, 0, 0, 0)))
    assert rig.vehicle.offboard is None and svc.last_wall is None and rig.said("NaN quaternion")


def _failsafe_step(rig, fs):
    """One flight-controller step's worth of failsafe on the fake vehicle: what its services reported, decided by
    the real failsafe, applied as FlightController._apply does."""
    v = rig.vehicle
    view = VehicleView(
        rig.clock,
        v.armed,
        v.landed is not LandedState.ON_GROUND,
        v.mode,
        True,
        1.0,
        0.0,
        0.0,
        landed=v.landed,
        flying=v.armed,
        silence=tuple(v.silence.items()),
    )
    d = fs.update(view)
    for r in d.reports:
        rig.port.statustext(r.text, r.severity)
    if d.offboard_lost:
        v.set_offboard(None)
    if isinstance(d.action, Mode):
        v.set_mode(d.action)


def test_losing_the_stream_in_offboard_holds():
    rig = Rig()
    rig.vehicle.mode = Mode.OFFBOARD
    fs = Failsafes(FlightControllerConfig)
    svc = OffboardService(rig.port)
    svc.handle(rig.link, _attitude())
    svc.poll(rig.clock)
    _failsafe_step(rig, fs)
    assert rig.vehicle.offboard is not None and rig.vehicle.mode is Mode.OFFBOARD
    rig.clock = FailsafeParams().offboard_loss_timeout + 0.01
    svc.poll(rig.clock)
    assert rig.vehicle.silence[Link.OFFBOARD] == rig.clock  # the service reports; the failsafe acts
    _failsafe_step(rig, fs)
    assert rig.vehicle.offboard is None and rig.vehicle.mode is Mode.HOLD and rig.said("offboard setpoints lost")


def _params_rig():
    rig = Rig()
    store = ParamStore(FlightController(FlightControllerConfig()))
    return rig, store, ParamService(store, rig.port)


def test_param_list_streams_a_slice_per_poll_to_the_requesting_link():
    rig, store, svc = _params_rig()
    svc.handle(rig.link, GCS.msg("param_request_list", 1, 1))
    svc.poll(0.0)
    first = rig.link.sent("PARAM_VALUE")
    assert len(first) == min(PER_POLL, len(store)) and [p.param_index for p in first] == list(range(len(first)))
    polls = 1
    got = len(first)
    while got < len(store):
        svc.poll(0.0)
        got += len(rig.link.sent("PARAM_VALUE"))
        polls += 1
    assert got == len(store) and polls == math.ceil(len(store) / PER_POLL)
    svc.poll(0.0)
    assert rig.link.sent() == []


def test_param_set_answers_with_the_value_in_force_and_says_why_when_refused():
    rig, store, svc = _params_rig()
    i = store.index["MPC_XY_CRUISE"]
    svc.handle(rig.link, GCS.msg("param_set", 1, 1, b"MPC_XY_CRUISE", 4.0, m.MAV_PARAM_TYPE_REAL32))
    (pv,) = rig.link.sent("PARAM_VALUE")
    assert text(pv.param_id) == "MPC_XY_CRUISE" and pv.param_index == i and pv.param_value == 4.0
    svc.handle(rig.link, GCS.msg("param_set", 1, 1, b"MPC_XY_CRUISE", -1.0, m.MAV_PARAM_TYPE_REAL32))
    (pv,) = rig.link.sent("PARAM_VALUE")
    assert pv.param_value == 4.0 and len(rig.texts) == 1
    svc.handle(rig.link, GCS.msg("param_set", 1, 1, b"NO_SUCH", 1.0, m.MAV_PARAM_TYPE_REAL32))
    (err,) = rig.link.sent()
    assert err.get_type() == "PARAM_ERROR" and text(err.param_id) == "NO_SUCH"
    assert err.error == m.MAV_PARAM_ERROR_DOES_NOT_EXIST and rig.said("unknown parameter NO_SUCH")


def test_an_unknown_name_or_index_to_a_read_gets_param_error_does_not_exist():
    rig, store, svc = _params_rig()
    svc.handle(rig.link, GCS.msg("param_request_read", 1, 1, b"NO_SUCH", -1))
    (err,) = rig.link.sent()
    assert err.get_type() == "PARAM_ERROR" and text(err.param_id) == "NO_SUCH" and err.param_index == -1
    assert (err.target_system, err.target_component) == (255, 190)
    svc.handle(rig.link, GCS.msg("param_request_read", 1, 1, b"", len(store)))
    (err,) = rig.link.sent()
    assert err.error == m.MAV_PARAM_ERROR_DOES_NOT_EXIST and err.param_index == len(store)
    svc.handle(rig.link, GCS.msg("param_request_read", 1, 1, b"MPC_XY_P", -1))  # a stored PX4 parameter
    (pv,) = rig.link.sent("PARAM_VALUE")
    assert pv.param_value == pytest.approx(0.95) and pv.param_index == store.index["MPC_XY_P"]


def test_a_changed_value_goes_to_every_link_once_it_is_5_ms_old_whoever_changed_it():
    rig, store, _ = _params_rig()
    other = FakeSender()  # a second link: another ground station
    links = (rig.link, other)
    port = dataclasses.replace(rig.port, broadcast=lambda send: [send(link.mav) for link in links])
    svc = ParamService(store, port)
    svc.handle(rig.link, GCS.msg("param_set", 1, 1, b"SYS_FAILURE_EN", param_to_wire(True, 0), m.MAV_PARAM_TYPE_INT32))
    assert len(rig.link.sent("PARAM_VALUE")) == 1 and other.sent() == []  # the answer, to the link it came from
    svc.poll(10.0)
    svc.poll(10.004)
    assert rig.link.sent() == [] and other.sent() == []  # noticed, sent 5 ms later (PX4's untransmitted ones)
    svc.poll(10.006)
    for link in links:
        (pv,) = link.sent("PARAM_VALUE")
        assert text(pv.param_id) == "SYS_FAILURE_EN" and param_from_wire(pv.param_type, pv.param_value) == 0
    svc.poll(10.1)
    assert rig.link.sent() == []  # once
    store.fc.set_takeoff_altitude(7.0)  # not through PARAM_SET: a command
    svc.poll(10.2)
    svc.poll(10.3)
    (pv,) = other.sent("PARAM_VALUE")
    assert text(pv.param_id) == "MIS_TAKEOFF_ALT" and pv.param_value == 7.0
    svc.handle(rig.link, GCS.msg("param_set", 1, 1, b"MPC_XY_P", 3.0, m.MAV_PARAM_TYPE_REAL32))  # refused
    rig.link.sent()
    svc.poll(10.4)
    svc.poll(10.5)
    assert rig.link.sent() == [] and other.sent() == []  # nothing changed


def _heartbeat(kind=m.MAV_TYPE_GCS):
    return GCS.msg("heartbeat", kind, m.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def test_gcs_loss_flies_the_configured_action_and_a_heartbeat_regains_the_link():
    rig = Rig()
    rig.vehicle.armed = True
    rig.vehicle.landed = LandedState.IN_AIR
    fs = Failsafes(FlightControllerConfig)
    svc = GcsLinkService(rig.port)
    svc.poll(100.0)
    _failsafe_step(rig, fs)
    assert rig.vehicle.silence[Link.GCS] is None and rig.vehicle.mode is Mode.HOLD  # nobody connected: no failsafe
    svc.handle(rig.link, _heartbeat(m.MAV_TYPE_QUADROTOR))
    assert svc.seen is None  # only ground stations count
    svc.handle(rig.link, _heartbeat())
    timeout = FailsafeParams().gcs_loss_timeout
    svc.poll(timeout - 0.1)
    _failsafe_step(rig, fs)
    assert rig.vehicle.mode is Mode.HOLD and not rig.texts
    rig.clock = timeout + 0.1
    svc.poll(rig.clock)
    _failsafe_step(rig, fs)
    assert rig.vehicle.mode is Mode.RTL and rig.said("ground station lost")
    svc.handle(rig.link, _heartbeat())
    svc.poll(rig.clock)
    _failsafe_step(rig, fs)
    assert rig.said("regained")
