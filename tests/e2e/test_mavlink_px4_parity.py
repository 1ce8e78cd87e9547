"""PX4 parity against the real processes (lockstep, 3× speed): the sensor and motor messages on request, and the
forwarding between the vehicle's links, also in a fleet on one shared ground-station port
(docs/px4-compatibility.md §1.2, §6)."""

import math
import time

import pytest

from tests.support.mavlink import Client, m
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port

SENSORS = {
    "HIGHRES_IMU": m.MAVLINK_MSG_ID_HIGHRES_IMU,
    "SCALED_IMU": m.MAVLINK_MSG_ID_SCALED_IMU,
    "SCALED_PRESSURE": m.MAVLINK_MSG_ID_SCALED_PRESSURE,
    "SERVO_OUTPUT_RAW": m.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
}


def _collect(c: Client, seconds: float) -> list:
    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        msg = c.conn.recv_match(blocking=True, timeout=0.1)
        if msg is not None and msg.get_type() != "BAD_DATA":
            out.append(msg)
    return out


def _heartbeat(c: Client) -> None:
    c.conn.mav.heartbeat_send(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, m.MAV_STATE_ACTIVE)


def _servos(s) -> tuple[int, int, int, int]:
    return s.servo1_raw, s.servo2_raw, s.servo3_raw, s.servo4_raw


def test_sensor_and_motor_messages_come_on_request_with_plausible_values(client):
    c = client
    for name, msg_id in SENSORS.items():  # every sensor stream is served on request, as PX4 SITL serves HIGHRES_IMU
        assert c.command(m.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 200_000) == m.MAV_RESULT_ACCEPTED, name
    att = c.recv(["ATTITUDE"])
    imu = c.recv(["HIGHRES_IMU"])
    acc = math.sqrt(imu.xacc**2 + imu.yacc**2 + imu.zacc**2)
    assert acc == pytest.approx(9.81, abs=0.1) and imu.zacc < -9.5  # at rest on the ground: specific force up
    assert 950.0 < imu.abs_pressure < 960.0 and imu.pressure_alt == pytest.approx(488.0, abs=1.0)  # home 488 m AMSL
    assert imu.fields_updated & 0x1FFF == 0x1FFF and math.sqrt(imu.xmag**2 + imu.ymag**2 + imu.zmag**2) > 0.1
    assert abs(imu.time_usec / 1000 - att.time_boot_ms) < 2000  # the simulated clock, as every stream
    scaled = c.recv(["SCALED_IMU"])
    assert -1030 < scaled.zacc < -970 and abs(scaled.xacc) < 50  # mG
    assert 950.0 < c.recv(["SCALED_PRESSURE"]).press_abs < 960.0  # hPa
    assert _servos(c.recv(["SERVO_OUTPUT_RAW"])) == (900,) * 4  # disarmed: PX4 SITL's disarmed PWM
    for name, msg_id in SENSORS.items():
        assert c.command(m.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, -1) == m.MAV_RESULT_ACCEPTED
        assert c.command(m.MAV_CMD_REQUEST_MESSAGE, msg_id) == m.MAV_RESULT_ACCEPTED
        c.recv([name], timeout=2)  # one, on request
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    c.recv(["HEARTBEAT"], cond=lambda h: h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
    deadline = time.monotonic() + 5
    while True:
        assert c.command(m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW) == m.MAV_RESULT_ACCEPTED
        pwm = _servos(c.recv(["SERVO_OUTPUT_RAW"], timeout=2))
        if pwm != (900,) * 4 or time.monotonic() > deadline:
            break
    assert all(1000 <= p < 1200 for p in pwm)  # armed on the ground: idling, far below hover


def _until_forwarded(sender, receiver, timeout: float = 20.0) -> None:
    """Heartbeat and probe until one probe from ``sender`` comes out on ``receiver``'s link: the vehicle has heard
    both clients (a loaded machine can take a while before the first one is processed)."""
    deadline = time.monotonic() + timeout
    n = 0
    while time.monotonic() < deadline:
        _heartbeat(sender)
        _heartbeat(receiver)
        sender.conn.mav.statustext_send(m.MAV_SEVERITY_DEBUG, f"probe {n}".encode())
        n += 1
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            x = receiver.conn.recv_match(type="STATUSTEXT", blocking=True, timeout=0.1)
            if x is not None and x.text.startswith("probe"):
                return
    raise AssertionError("the vehicle never forwarded between its links")


@pytest.fixture
def links(procs):
    """A vehicle with both PX4 SITL links: a ground station (255) on one, an API client (245) on the other."""
    zp = free_port()
    gcs, api = Client(udp_port()), Client(udp_port())
    api.conn.mav.srcSystem = 245
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "120", "--no-figure"))
    procs.start(
        "autopilot",
        autopilot_args(
            zp, "--mavlink", f"gcs=udpout:127.0.0.1:{gcs.port}", "--mavlink", f"api=udpout:127.0.0.1:{api.port}"
        ),
    )
    for c in (gcs, api):
        c.recv(
            ["SYS_STATUS"], timeout=30, cond=lambda s: s.onboard_control_sensors_health & m.MAV_SYS_STATUS_PREARM_CHECK
        )
        _heartbeat(c)  # each link has heard its client (PX4 forwards only to links that have)
    _until_forwarded(gcs, api)
    _until_forwarded(api, gcs)
    yield gcs, api
    gcs.close()
    api.close()


def test_a_statustext_from_the_api_link_reaches_the_ground_station_and_nothing_comes_back(links):
    gcs, api = links
    api.conn.mav.statustext_send(m.MAV_SEVERITY_INFO, b"hello from the api link")
    got = gcs.recv(["STATUSTEXT"], timeout=5, cond=lambda s: s.text == "hello from the api link")
    assert (got.get_srcSystem(), got.get_srcComponent()) == (245, 190)  # unchanged, not re-sent as the vehicle
    # a message from the vehicle's own autopilot (its own traffic coming back) is not forwarded: the marker sent
    # after it arrives alone
    api.conn.mav.srcSystem, api.conn.mav.srcComponent = 1, 1
    api.conn.mav.statustext_send(m.MAV_SEVERITY_INFO, b"an echo of the vehicle")
    api.conn.mav.srcSystem, api.conn.mav.srcComponent = 245, 190
    api.conn.mav.statustext_send(m.MAV_SEVERITY_INFO, b"marker")
    gcs.recv(["STATUSTEXT"], timeout=5, cond=lambda s: s.text == "marker")
    assert "an echo of the vehicle" not in gcs.texts
    # the ground station's own traffic never comes back to it; its broadcast reaches the API client
    gcs.conn.mav.statustext_send(m.MAV_SEVERITY_INFO, b"hello from the ground station")
    api.recv(["STATUSTEXT"], timeout=5, cond=lambda s: s.text == "hello from the ground station")
    assert not [x for x in _collect(gcs, 1.0) if x.get_srcSystem() == 255]
    assert not [x for x in _collect(api, 0.5) if x.get_srcSystem() == 245]
    # a command for the vehicle alone is answered and kept
    assert api.command(31337) == m.MAV_RESULT_UNSUPPORTED
    assert not [x for x in _collect(gcs, 1.0) if x.get_type() == "COMMAND_LONG"]


@pytest.mark.sitl(vehicles=2, speed=3, shared_gcs_port=True)
def test_a_fleet_on_one_ground_station_port_does_not_echo_each_others_traffic(sitl):
    one, two = sitl.vehicles
    gcs, api1 = Client(one.gcs_port), Client(one.api_port)  # the shared 14550, and vehicle 1's API port
    api1.conn.mav.srcSystem = 245
    try:
        heard = set()
        while heard != {1, 2}:
            heard.add(gcs.recv(["HEARTBEAT"], timeout=10).get_srcSystem())  # both vehicles send to the shared port
        api1.recv(["HEARTBEAT"], timeout=10)
        _heartbeat(api1)
        _heartbeat(gcs)  # reaches both vehicles
        time.sleep(0.3)
        api1.drain()
        gcs.conn.mav.command_long_send(2, 1, 31337, 0, 0, 0, 0, 0, 0, 0, 0)  # for vehicle 2 only
        ack = gcs.recv(["COMMAND_ACK"], timeout=5, cond=lambda a: a.command == 31337)
        assert ack.get_srcSystem() == 2 and ack.result == m.MAV_RESULT_UNSUPPORTED
        gcs.conn.mav.statustext_send(m.MAV_SEVERITY_INFO, b"to everyone")
        on_shared = _collect(gcs, 1.5)
        assert not [x for x in on_shared if x.get_srcSystem() == 255], "a vehicle echoed the ground station"
        assert [x for x in on_shared if x.get_type() == "COMMAND_ACK"] == []  # one answer, from vehicle 2 only
        on_api1 = _collect(api1, 0.5)
        assert [x for x in on_api1 if x.get_type() == "COMMAND_LONG"] == []  # system 2 was never heard there
        assert [x.text for x in on_api1 if x.get_type() == "STATUSTEXT" and x.get_srcSystem() == 255] == [
            "to everyone"
        ]  # the broadcast, once
    finally:
        gcs.close()
        api1.close()
