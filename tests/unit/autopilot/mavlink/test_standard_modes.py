"""The standard-modes service in-process (autopilot/mavlink/standard_modes.py): AVAILABLE_MODES on request,
DO_SET_STANDARD_MODE, CURRENT_MODE on change, AVAILABLE_MODES_MONITOR after a change of the set; the messages
encoded through a common-dialect encoder and decoded with pymavlink's ``all`` dialect (tests/support/mavlink_fakes)."""

import math

import pytest
from pymavlink.dialects.v20 import all as a

from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import Mode, StandardMode
from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.mavlink import dialect
from autopilot.mavlink.commands import CommandService
from autopilot.mavlink.snapshot import telemetry_from
from autopilot.mavlink.standard_modes import (
    StandardModesService,
    available_modes,
    request_available_modes,
    set_standard_mode,
)
from autopilot.mavlink.streams import available_modes_monitor, current_mode
from autopilot.mavlink.streams.registry import STREAMS
from tests.support.mavlink_fakes import Client, FakeSender, FakeVehicle, Rig

NAN = math.nan
ADVANCED = a.MAV_MODE_PROPERTY_ADVANCED


def _service(vehicle=None):
    rig = Rig(vehicle)
    commands = CommandService(rig.port)
    commands.register(m.MAV_CMD_DO_SET_STANDARD_MODE, set_standard_mode)
    commands.register_request(dialect.MAVLINK_MSG_ID_AVAILABLE_MODES, request_available_modes)
    return rig, commands


def _long(cmd, *params):
    p = list(params) + [NAN] * (7 - len(params))
    return Client().msg("command_long", 1, 1, cmd, 0, *p)


def _types(link: FakeSender):
    return [x.get_type() for x in link.sent()]


def test_the_development_classes_are_the_standard_definitions():
    # The CRC extra and the wire layout are what receivers check: the same in pymavlink's `all` dialect.
    for msg_id in (435, 436, 437):
        dev_cls = dialect.dev.mavlink_map[msg_id]
        assert dev_cls.crc_extra == a.mavlink_map[msg_id].crc_extra
        assert dev_cls.unpacker.format == a.mavlink_map[msg_id].unpacker.format
        assert msg_id not in m.mavlink_map  # why dialect.py exists: common at 2.4.50 lacks them
    assert (dialect.MAV_MODE_PROPERTY_ADVANCED, dialect.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE) == (1, 2)


def test_request_all_lists_every_mode_once_in_px4_order_after_the_ack():
    rig, commands = _service()
    commands.handle(rig.link, _long(m.MAV_CMD_REQUEST_MESSAGE, dialect.MAVLINK_MSG_ID_AVAILABLE_MODES, 0))
    msgs = rig.link.sent()
    assert msgs[0].get_type() == "COMMAND_ACK" and msgs[0].result == m.MAV_RESULT_ACCEPTED
    modes = msgs[1:]
    assert [x.get_type() for x in modes] == ["AVAILABLE_MODES"] * len(Mode)
    assert [x.mode_index for x in modes] == list(range(1, len(Mode) + 1))
    assert {x.number_modes for x in modes} == {len(Mode)}
    by_custom = {x.custom_mode: x for x in modes}
    assert set(by_custom) == {mode.custom_mode for mode in Mode}
    order = [Mode.from_custom_mode(x.custom_mode).px4.nav_state for x in modes]
    assert order == sorted(order)
    mission = by_custom[Mode.MISSION.custom_mode]
    assert (mission.standard_mode, mission.properties, mission.mode_name) == (a.MAV_STANDARD_MODE_MISSION, ADVANCED, "")
    rtl = by_custom[Mode.RTL.custom_mode]
    assert rtl.standard_mode == a.MAV_STANDARD_MODE_SAFE_RECOVERY and rtl.mode_name == ""
    hold = by_custom[Mode.HOLD.custom_mode]
    assert (hold.standard_mode, hold.properties, hold.mode_name) == (a.MAV_STANDARD_MODE_NON_STANDARD, ADVANCED, "Hold")
    assert by_custom[Mode.OFFBOARD.custom_mode].mode_name == "Offboard"
    assert all(not x.properties & a.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE for x in modes)


def test_request_one_index_and_nan_as_all():
    rig, commands = _service()
    expected = available_modes(tuple(Mode))
    commands.handle(rig.link, _long(m.MAV_CMD_REQUEST_MESSAGE, dialect.MAVLINK_MSG_ID_AVAILABLE_MODES, 2))
    (one,) = rig.link.sent("AVAILABLE_MODES")
    assert (one.mode_index, one.custom_mode, one.number_modes) == (2, expected[1].custom_mode, len(expected))
    commands.handle(rig.link, _long(m.MAV_CMD_REQUEST_MESSAGE, dialect.MAVLINK_MSG_ID_AVAILABLE_MODES, NAN))
    assert len(rig.link.sent("AVAILABLE_MODES")) == len(expected)


@pytest.mark.parametrize("index", [len(Mode) + 1, -1, 1e9, math.inf])
def test_request_beyond_the_modes_is_denied_with_a_reason_and_sends_nothing(index):
    rig, commands = _service()
    commands.handle(rig.link, _long(m.MAV_CMD_REQUEST_MESSAGE, dialect.MAVLINK_MSG_ID_AVAILABLE_MODES, index))
    msgs = rig.link.sent()
    assert [x.get_type() for x in msgs] == ["COMMAND_ACK"] and msgs[0].result == m.MAV_RESULT_DENIED
    assert rig.said("available modes: no mode index")


def test_other_requests_still_reach_the_streams_and_autopilot_version():
    rig, commands = _service()
    commands.handle(rig.link, _long(m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
    assert _types(rig.link) == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    with pytest.raises(ValueError):
        commands.register_request(dialect.MAVLINK_MSG_ID_AVAILABLE_MODES, request_available_modes)
    with pytest.raises(ValueError):  # a stream already answers it
        commands.register_request(dialect.MAVLINK_MSG_ID_CURRENT_MODE, request_available_modes)


@pytest.mark.parametrize("mode", [mode for mode in Mode if mode.standard_mode != StandardMode.NON_STANDARD])
def test_set_standard_mode_switches_through_the_vehicle(mode):
    rig, commands = _service()
    commands.handle(rig.link, _long(m.MAV_CMD_DO_SET_STANDARD_MODE, int(mode.standard_mode)))
    (ack,) = rig.link.sent("COMMAND_ACK")
    assert ack.command == m.MAV_CMD_DO_SET_STANDARD_MODE and ack.result == m.MAV_RESULT_ACCEPTED
    assert rig.vehicle.calls == [("set_mode", mode)] and rig.vehicle.mode is mode


def test_a_refused_switch_is_temporarily_rejected_with_the_vehicles_reason():
    rig, commands = _service()
    rig.vehicle.allow = False
    commands.handle(rig.link, _long(m.MAV_CMD_DO_SET_STANDARD_MODE, StandardMode.MISSION))
    assert rig.link.sent("COMMAND_ACK")[0].result == m.MAV_RESULT_TEMPORARILY_REJECTED
    assert rig.said("set_mode refused: test") and rig.vehicle.mode is Mode.HOLD


@pytest.mark.parametrize(
    ("param1", "text"),
    [
        (StandardMode.CRUISE, "CRUISE not supported"),
        (StandardMode.NON_STANDARD, "NON_STANDARD not supported"),
        (42, "42 not supported"),
        (NAN, "param1 must be a standard mode"),
        (math.inf, "param1 must be a standard mode"),
    ],
)
def test_standard_modes_it_does_not_fly_fail_as_px4_answers_and_change_nothing(param1, text):
    rig, commands = _service()
    commands.handle(rig.link, _long(m.MAV_CMD_DO_SET_STANDARD_MODE, param1))
    assert rig.link.sent("COMMAND_ACK")[0].result == m.MAV_RESULT_FAILED
    assert rig.said(text) and rig.vehicle.calls == [] and rig.vehicle.mode is Mode.HOLD


def test_a_mode_the_vehicle_does_not_offer_is_not_selected_by_its_standard_mode():
    rig, commands = _service(FakeVehicle(available_modes=(Mode.HOLD, Mode.LAND)))
    commands.handle(rig.link, _long(m.MAV_CMD_DO_SET_STANDARD_MODE, StandardMode.MISSION))
    assert rig.link.sent("COMMAND_ACK")[0].result == m.MAV_RESULT_FAILED and rig.vehicle.calls == []
    commands.handle(rig.link, _long(m.MAV_CMD_REQUEST_MESSAGE, dialect.MAVLINK_MSG_ID_AVAILABLE_MODES, 0))
    modes = rig.link.sent("AVAILABLE_MODES")
    assert [x.custom_mode for x in modes] == [Mode.HOLD.custom_mode, Mode.LAND.custom_mode]


def test_current_mode_is_broadcast_on_every_mode_change_only():
    rig = Rig()
    svc = StandardModesService(rig.port)
    svc.poll(0.0)
    svc.poll(0.1)
    assert rig.link.sent() == []  # no change: the stream alone reports it
    rig.vehicle.mode = Mode.RTL
    svc.poll(0.2)
    (cur,) = rig.link.sent("CURRENT_MODE")
    assert (cur.standard_mode, cur.custom_mode, cur.intended_custom_mode) == (
        a.MAV_STANDARD_MODE_SAFE_RECOVERY,
        Mode.RTL.custom_mode,
        Mode.RTL.custom_mode,
    )
    svc.poll(0.3)
    assert rig.link.sent() == []


def test_monitor_seq_bumps_when_the_set_of_modes_changes_and_only_then():
    rig = Rig()
    svc = StandardModesService(rig.port)
    svc.poll(0.0)
    assert svc.monitor_seq is None and rig.link.sent() == []
    rig.vehicle.available_modes = (Mode.HOLD, Mode.LAND)
    svc.poll(0.1)
    assert svc.monitor_seq == 1
    (mon,) = rig.link.sent("AVAILABLE_MODES_MONITOR")
    assert mon.seq == 1
    svc.poll(0.2)
    assert svc.monitor_seq == 1 and rig.link.sent() == []
    rig.vehicle.available_modes = tuple(Mode)
    svc.poll(0.3)
    assert svc.monitor_seq == 2 and rig.link.sent("AVAILABLE_MODES_MONITOR")[0].seq == 2


def test_streams_send_current_mode_always_and_the_monitor_only_after_a_change():
    t = telemetry_from(FlightController(FlightControllerConfig()), None)
    link = FakeSender()
    current_mode.send(link.mav, t._replace(mode=Mode.MISSION))
    (cur,) = link.sent("CURRENT_MODE")
    assert (cur.standard_mode, cur.custom_mode) == (a.MAV_STANDARD_MODE_MISSION, Mode.MISSION.custom_mode)
    available_modes_monitor.send(link.mav, t)
    assert link.sent() == []
    available_modes_monitor.send(link.mav, t._replace(modes_seq=3))
    assert link.sent("AVAILABLE_MODES_MONITOR")[0].seq == 3
    # PX4's rates in its NORMAL and ONBOARD sets (mavlink_main.cpp: CURRENT_MODE 0.5 Hz, AVAILABLE_MODES 0.3 Hz)
    assert (STREAMS[436].gcs_hz, STREAMS[436].api_hz) == (0.5, 0.5)
    assert (STREAMS[437].gcs_hz, STREAMS[437].api_hz) == (0.3, 0.3)


def test_frames_keep_the_links_sequence_and_ids():
    link = FakeSender(sysid=7)
    link.mav.heartbeat_send(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_PX4, 0, 0, 0)
    current_mode.send_mode(link.mav, Mode.LAND)
    link.mav.heartbeat_send(m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_PX4, 0, 0, 0)
    msgs = link.sent()
    assert [x.get_seq() for x in msgs] == [0, 1, 2]
    assert {(x.get_srcSystem(), x.get_srcComponent()) for x in msgs} == {(7, 1)}


def test_frames_are_the_same_from_a_common_and_an_all_dialect_encoder():
    # The real links' encoder is mavutil's dialect (`all` by default), the fake sender's is common: same bytes.
    frames = []
    for module in (m, a):
        out = []

        class File:
            def write(self, data, out=out):
                out.append(bytes(data))

        mav = module.MAVLink(File(), srcSystem=3, srcComponent=1)
        dialect.send_available_modes(mav, 6, 2, 6, Mode.MISSION.custom_mode, ADVANCED, "")
        current_mode.send_mode(mav, Mode.HOLD)
        dialect.send_available_modes_monitor(mav, 300)  # seq is a uint8: wraps
        frames.append(out)
    assert frames[0] == frames[1]
    all_native = a.MAVLink(None, srcSystem=3, srcComponent=1).available_modes_encode(
        6, 2, 6, Mode.MISSION.custom_mode, ADVANCED, b""
    )
    assert frames[1][0] == bytes(all_native.pack(a.MAVLink(None, srcSystem=3, srcComponent=1)))
    parser = a.MAVLink(None)
    assert parser.parse_buffer(frames[0][2])[0].seq == 300 & 0xFF


class _ChangingModes(FlightController):
    """A flight controller whose set of modes a test can change (the real one always flies every Mode)."""

    modes: tuple = tuple(Mode)

    @property
    def available_modes(self):
        return self.modes


def test_the_interface_streams_current_mode_and_the_monitor_once_the_set_changed():
    import time

    from autopilot.mavlink.interface import MavlinkInterface
    from autopilot.mavlink.link import Endpoint
    from autopilot.params import ParamStore
    from tests.support.loopback_peer import Peer

    peer = Peer(255)
    fc = _ChangingModes(FlightControllerConfig())
    iface = MavlinkInterface(
        fc, 1, [Endpoint(f"udpout:127.0.0.1:{peer.port}", "gcs")], lambda: telemetry_from(fc, None), ParamStore(fc)
    )

    def received(kind, n):
        deadline = time.monotonic() + 5.0  # delivery over loopback, not a timing check
        while time.monotonic() < deadline:
            peer.read()
            got = [x for x in peer.from_vehicle if x.get_type() == kind]
            if len(got) >= n:
                return got
            time.sleep(0.01)
        raise AssertionError(f"fewer than {n} {kind}")

    try:
        iface.poll(100.0)  # every stream is due at first: CURRENT_MODE, not yet the monitor
        (cur,) = received("CURRENT_MODE", 1)
        assert cur.custom_mode == Mode.HOLD.custom_mode and cur.standard_mode == StandardMode.NON_STANDARD
        fc.modes = (Mode.HOLD, Mode.LAND)
        iface.poll(100.1)  # the change: broadcast at once
        iface.poll(104.0)  # the 0.3 Hz stream, now with the seq in the telemetry
        monitors = received("AVAILABLE_MODES_MONITOR", 2)
        assert [x.seq for x in monitors] == [1, 1]
        assert len(received("CURRENT_MODE", 2)) == 2  # and the 0.5 Hz stream again
    finally:
        iface.close()
        peer.conn.close()
