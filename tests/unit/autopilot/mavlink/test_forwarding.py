"""Forwarding between the vehicle's MAVLink links, PX4's rule (mavlink_main.cpp forward_message), in-process: a real
MavlinkInterface with two real Links on loopback UDP and a pymavlink client on each (docs/px4-compatibility.md §6)."""

import time

import pytest

from autopilot.common.mavlink_dialect import mavutil
from autopilot.flight_controller import FlightController, FlightControllerConfig
from autopilot.mavlink.interface import MavlinkInterface
from autopilot.mavlink.link import Endpoint, Link
from autopilot.mavlink.snapshot import telemetry_from
from autopilot.params import ParamStore
from tests.support.loopback_peer import Peer
from tests.support.procs import udp_port

m = mavutil.mavlink
KEY = bytes(range(32))


class Vehicle:
    """Vehicle 1 with a ground-station link to ``gcs`` and an API link to ``api``."""

    def __init__(self, key: bytes | None = None) -> None:
        self.gcs, self.api = Peer(255, key=key), Peer(245, key=key)
        fc = FlightController(FlightControllerConfig())
        endpoints = [
            Endpoint(f"udpout:127.0.0.1:{self.gcs.port}", "gcs"),
            Endpoint(f"udpout:127.0.0.1:{self.api.port}", "api"),
        ]
        self.iface = MavlinkInterface(
            fc, 1, endpoints, lambda: telemetry_from(fc, None), ParamStore(fc), signing_key=key
        )
        self.gcs_link, self.api_link = self.iface.links
        self.pump(0.2)  # the vehicle talks first; the clients learn its address from its heartbeat
        for peer in (self.gcs, self.api):
            assert any(x.get_type() == "HEARTBEAT" for x in peer.from_vehicle)

    def pump(self, seconds: float = 0.15) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.iface.poll(time.monotonic())
            self.gcs.read()
            self.api.read()
            time.sleep(0.005)

    def hello(self, *peers: Peer) -> None:
        """Each peer sends its own heartbeat, so that its link has heard it."""
        for p in peers:
            p.send_as(p.conn.mav.srcSystem, "heartbeat", m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        self.pump()
        for p in peers:
            p.got.clear()
        for link in self.iface.links:
            link.forwarded = 0  # count from here

    def close(self) -> None:
        self.iface.close()
        self.gcs.conn.close()
        self.api.conn.close()


@pytest.fixture
def vehicle():
    v = Vehicle()
    yield v
    v.close()


def _texts(peer: Peer) -> list[str]:
    return [s.text for s in peer.received("STATUSTEXT")]


def test_a_statustext_from_the_api_link_reaches_the_ground_station_link_unchanged(vehicle):
    vehicle.hello(vehicle.gcs, vehicle.api)
    sent = vehicle.api.send_as(245, "statustext", m.MAV_SEVERITY_INFO, b"hello from the api link")
    vehicle.pump()
    (got,) = vehicle.gcs.received("STATUSTEXT")
    assert got.text == "hello from the api link" and bytes(got.get_msgbuf()) == sent  # header and seq as sent
    assert (got.get_srcSystem(), got.get_srcComponent()) == (245, 190)
    assert vehicle.api.received("STATUSTEXT") == []  # never back to the link it came from
    assert vehicle.gcs_link.forwarded == 1 and vehicle.api_link.forwarded == 0


def test_a_broadcast_goes_only_to_links_that_have_heard_someone(vehicle):
    vehicle.hello(vehicle.api)  # the ground station has not spoken yet
    vehicle.api.send_as(245, "statustext", m.MAV_SEVERITY_INFO, b"anyone there?")
    vehicle.pump()
    assert _texts(vehicle.gcs) == [] and vehicle.gcs_link.forwarded == 0  # PX4: component_was_seen(0) is false
    vehicle.hello(vehicle.gcs)
    vehicle.api.send_as(245, "statustext", m.MAV_SEVERITY_INFO, b"now?")
    vehicle.pump()
    assert _texts(vehicle.gcs) == ["now?"]


def test_heartbeats_are_forwarded_as_px4_does_by_default(vehicle):
    vehicle.hello(vehicle.gcs, vehicle.api)
    vehicle.gcs.send_as(255, "heartbeat", m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    vehicle.pump()
    (hb,) = vehicle.api.received("HEARTBEAT")
    assert hb.get_srcSystem() == 255 and hb.type == m.MAV_TYPE_GCS  # MAV_HB_FORW_EN = 1
    assert vehicle.gcs.received("HEARTBEAT") == []


def test_a_message_for_this_vehicle_alone_is_kept(vehicle):
    vehicle.hello(vehicle.gcs, vehicle.api)
    vehicle.api.send_as(245, "command_long", 1, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0)
    vehicle.pump()
    assert vehicle.gcs.received("COMMAND_LONG") == [] and vehicle.gcs_link.forwarded == 0
    (ack,) = [x for x in vehicle.api.from_vehicle if x.get_type() == "COMMAND_ACK"]  # and answered
    assert ack.result == m.MAV_RESULT_UNSUPPORTED


def test_nothing_from_this_vehicles_autopilot_is_forwarded_or_heard(vehicle):
    vehicle.hello(vehicle.gcs, vehicle.api)
    vehicle.api.send_as(1, "statustext", m.MAV_SEVERITY_INFO, b"an echo of the vehicle", compid=1)
    vehicle.api.send_as(1, "heartbeat", m.MAV_TYPE_QUADROTOR, m.MAV_AUTOPILOT_PX4, 0, 0, 0, compid=1)
    vehicle.pump()
    assert vehicle.gcs_link.forwarded == 0 and (1, 1) not in vehicle.api_link.seen
    # so a message for another component of this vehicle has nowhere to go either (no loop back to us)
    vehicle.gcs.send_as(255, "command_long", 1, 0, 31337, 0, 0, 0, 0, 0, 0, 0, 0)
    vehicle.pump()
    assert vehicle.api.received("COMMAND_LONG") == []


def test_a_message_for_another_system_goes_only_where_that_system_was_heard(vehicle):
    vehicle.hello(vehicle.gcs, vehicle.api)
    vehicle.gcs.send_as(255, "command_long", 42, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0)
    vehicle.pump()
    assert vehicle.api.received("COMMAND_LONG") == []  # system 42 unknown: nowhere
    vehicle.api.send_as(42, "heartbeat", m.MAV_TYPE_ONBOARD_CONTROLLER, m.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    vehicle.pump()
    assert (42, 190) in vehicle.api_link.seen
    for target in ((42, 190), (42, 0), (42, 7)):
        vehicle.gcs.send_as(255, "command_long", *target, 31337, 0, 0, 0, 0, 0, 0, 0, 0)
    vehicle.pump()
    got = vehicle.api.received("COMMAND_LONG")
    assert [(c.target_system, c.target_component) for c in got] == [(42, 190), (42, 0)]  # not component 7
    assert all(c.get_srcSystem() == 255 for c in got) and vehicle.gcs.received("COMMAND_LONG") == []


def test_a_type_pymavlink_does_not_know_is_forwarded_as_a_broadcast(vehicle):
    vehicle.hello(vehicle.gcs, vehicle.api)
    frame = bytes([0xFD, 2, 0, 0, 7, 245, 190, 0x39, 0x30, 0x00, 0xAA, 0xBB, 0x12, 0x34])  # msgid 12345
    vehicle.api.conn.write(frame)
    vehicle.pump()
    assert vehicle.gcs_link.forwarded == 1  # PX4 forwards what it cannot decode, as having no target


def test_with_signing_only_accepted_traffic_is_forwarded():
    v = Vehicle(key=KEY)
    try:
        v.hello(v.gcs, v.api)
        v.api.send_as(245, "statustext", m.MAV_SEVERITY_INFO, b"unsigned", signed=False)
        v.api.conn.write(bytes([0xFD, 2, 0, 0, 8, 245, 190, 0x39, 0x30, 0x00, 0xAA, 0xBB, 0x12, 0x34]))  # unknown
        v.pump()
        assert v.gcs_link.forwarded == 0 and _texts(v.gcs) == []  # rejected (or unchecked): not forwarded
        v.api.send_as(245, "statustext", m.MAV_SEVERITY_INFO, b"signed", signed=True)
        v.api.send_as(245, "param_request_list", 0, 0, signed=False)  # unsigned, but read-only: accepted
        v.pump()
        assert _texts(v.gcs) == ["signed"] and len(v.gcs.received("PARAM_REQUEST_LIST")) == 1
        assert v.gcs.received("STATUSTEXT")[0].get_signed()  # forwarded as sent: the API client's signature holds
        assert not v.gcs.received("PARAM_REQUEST_LIST")[0].get_signed()
    finally:
        v.close()


def test_has_seen_follows_px4s_component_was_seen():
    link = Link(Endpoint(f"udpout:127.0.0.1:{udp_port()}", "gcs"), 1)
    try:
        assert not link.has_seen(0, 0) and not link.has_seen(255, 0)
        link.heard(255, 190)
        assert link.has_seen(0, 0) and link.has_seen(255, 0) and link.has_seen(255, 190)
        assert not link.has_seen(255, 1) and not link.has_seen(254, 0)
    finally:
        link.close()


def test_an_injected_outage_lets_its_ack_out_last_and_then_sends_nothing(vehicle):
    vehicle.hello(vehicle.gcs, vehicle.api)
    for peer in (vehicle.gcs, vehicle.api):
        peer.from_vehicle.clear()
    vehicle.gcs.conn.mav.command_long_send(
        1, 1, m.MAV_CMD_INJECT_FAILURE, 0, m.FAILURE_UNIT_SYSTEM_MAVLINK_SIGNAL, m.FAILURE_TYPE_OFF, 0, 5.0, 0, 0, 0
    )
    time.sleep(0.05)
    later = time.monotonic() + 10  # every stream is due in this poll, the one that takes the command
    vehicle.iface.poll(later)
    vehicle.iface.poll(later + 1)
    time.sleep(0.05)
    vehicle.gcs.read()
    vehicle.api.read()
    assert [x.get_type() for x in vehicle.gcs.from_vehicle][-1:] == ["COMMAND_ACK"]
    assert vehicle.api.from_vehicle == []
    vehicle.iface.poll(later + 6)  # over: the vehicle talks again
    time.sleep(0.05)
    vehicle.gcs.read()
    assert any(getattr(x, "text", "") == "MAVLink outage over" for x in vehicle.gcs.from_vehicle)


def test_another_component_of_this_vehicle_is_forwarded_and_its_batteries_reported_but_not_a_payloads(vehicle):
    # PX4's test_mavlink_battery_status: a smart battery (component 180 of system 1) on one link
    vehicle.hello(vehicle.gcs, vehicle.api)
    cells = [4000] * 4 + [65535] * 6
    for battery_id, function, temperature in (
        (122, m.MAV_BATTERY_FUNCTION_PAYLOAD, 2600),
        (120, m.MAV_BATTERY_FUNCTION_ALL, 2600),
        (121, m.MAV_BATTERY_FUNCTION_ALL, 32767),
    ):
        vehicle.api.send_as(
            1,
            "battery_status",
            battery_id,
            function,
            m.MAV_BATTERY_TYPE_LIPO,
            temperature,
            cells,
            -1,
            -1,
            -1,
            80,
            compid=180,
        )
    vehicle.pump()
    forwarded = [b for b in vehicle.gcs.from_vehicle if b.get_type() == "BATTERY_STATUS"]  # system 1's traffic
    assert sorted((b.get_srcComponent(), b.id) for b in forwarded if b.get_srcComponent() == 180) == [
        (180, 120),
        (180, 121),
        (180, 122),
    ]
    vehicle.api_link.set_interval(m.MAVLINK_MSG_ID_BATTERY_STATUS, 100_000)
    vehicle.pump(0.3)
    own = {b.id: b for b in vehicle.api.from_vehicle if b.get_type() == "BATTERY_STATUS" and b.get_srcComponent() == 1}
    assert set(own) == {0, 120, 121}  # never the payload's
    assert own[120].temperature == 2600 and own[121].temperature == 32767 and list(own[121].voltages) == cells


def test_streams_are_paced_on_the_faster_of_the_wall_and_the_simulated_clock():
    from autopilot.mavlink.interface import stream_clock

    assert stream_clock(0.0, None, 5.0, 0.0) == 5.0
    assert stream_clock(5.0, (5.0, 0.0), 5.1, 0.2) == pytest.approx(5.2)  # lockstep at speed 2: simulated time
    assert stream_clock(5.2, (5.1, 0.2), 5.3, 0.2) == pytest.approx(5.4)  # the simulation stalls: wall time
    assert stream_clock(5.4, (5.3, 0.2), 5.31, 100.0) == pytest.approx(6.4)  # a jump counts 1 s at most
    assert stream_clock(6.4, (5.31, 100.0), 5.32, 0.0) == pytest.approx(6.41)  # never backwards
