"""The MAVLink vehicle interface with a real client (pymavlink) against the real processes (lockstep, 3× speed)."""

import os
import time

import pytest

from tests.support.mavlink import NAN, Client, m
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port


@pytest.fixture
def vehicle(procs):
    zp, up = free_port(), udp_port()
    client = Client(up)
    sim = procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "120", "--no-figure"))
    ap = procs.start("autopilot", autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    client.recv(["HEARTBEAT"], timeout=30)
    # like a ground station: wait until the vehicle says it can arm
    client.recv(
        ["SYS_STATUS"], timeout=30, cond=lambda s: s.onboard_control_sensors_health & m.MAV_SYS_STATUS_PREARM_CHECK
    )
    yield client, sim, ap
    client.close()


def test_identity_is_a_px4_quadrotor_speaking_mavlink2(vehicle):
    c, _, _ = vehicle
    hb = c.recv(["HEARTBEAT"])
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert hb.autopilot == m.MAV_AUTOPILOT_PX4 and hb.type == m.MAV_TYPE_QUADROTOR
    assert hb.base_mode & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and not hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == (4 << 16) | (3 << 24)  # AUTO.LOITER (hold)
    assert hb.system_status == m.MAV_STATE_STANDBY
    assert hb.get_msgbuf()[0] == 0xFD  # MAVLink 2 framing
    assert c.command(m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == m.MAV_RESULT_ACCEPTED
    v = c.recv(["AUTOPILOT_VERSION"])
    assert v.capabilities & m.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert v.capabilities & m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    assert c.command(m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1) == m.MAV_RESULT_ACCEPTED
    c.recv(["AUTOPILOT_VERSION"])


def test_telemetry_set_carries_simulated_time_and_health(vehicle):
    c, _, _ = vehicle
    for kind in (
        "SYS_STATUS",
        "ATTITUDE",
        "ATTITUDE_QUATERNION",
        "LOCAL_POSITION_NED",
        "GLOBAL_POSITION_INT",
        "GPS_RAW_INT",
        "EXTENDED_SYS_STATE",
        "VFR_HUD",
        "HOME_POSITION",
        "ATTITUDE_TARGET",
        "DEBUG_VECT",
        "BATTERY_STATUS",
        "MISSION_CURRENT",
    ):
        c.recv([kind], timeout=10)
    st = c.recv(["SYS_STATUS"])
    prearm = m.MAV_SYS_STATUS_PREARM_CHECK
    assert st.onboard_control_sensors_health & prearm  # armable on the ground
    assert st.onboard_control_sensors_present & m.MAV_SYS_STATUS_SENSOR_GPS
    assert 16000 < st.voltage_battery < 17000 and 90 <= st.battery_remaining <= 100
    bat = c.recv(["BATTERY_STATUS"], timeout=5)
    assert bat.voltages[0] > 4000 and bat.battery_remaining > 90
    c.drain()
    a1 = c.recv(["ATTITUDE"])
    time.sleep(1.0)
    c.drain()
    a2 = c.recv(["ATTITUDE"])
    assert a2.time_boot_ms - a1.time_boot_ms > 1500  # simulated time runs at 3× the wall clock
    names = set()
    while len(names) < 4:
        names.add(c.recv(["DEBUG_VECT"]).name)
    assert names == {"ASMC_S", "ASMC_KA", "ASMC_G", "ASMC_TQ"}
    home = c.recv(["HOME_POSITION"])
    assert abs(home.latitude * 1e-7 - 47.397742) < 1e-6


def test_set_message_interval_and_request_message(vehicle):
    c, _, _ = vehicle
    assert c.command(m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_VFR_HUD, -1) == m.MAV_RESULT_ACCEPTED
    time.sleep(0.3)
    c.drain()  # what was sent before the change
    deadline = time.monotonic() + 1.5
    while time.monotonic() < deadline:
        msg = c.conn.recv_match(blocking=True, timeout=0.1)
        assert msg is None or msg.get_type() != "VFR_HUD", "VFR_HUD still streaming after interval -1"
    assert c.command(m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_VFR_HUD) == m.MAV_RESULT_ACCEPTED
    c.recv(["VFR_HUD"], timeout=2)  # one on request
    assert c.command(m.MAV_CMD_SET_MESSAGE_INTERVAL, m.MAVLINK_MSG_ID_VFR_HUD, 0) == m.MAV_RESULT_ACCEPTED
    c.recv(["VFR_HUD"], timeout=3)  # back to its default rate
    assert c.command(m.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000) == m.MAV_RESULT_DENIED
    assert c.command(m.MAV_CMD_REQUEST_MESSAGE, 9999) == m.MAV_RESULT_DENIED


def test_arm_takeoff_land_and_auto_disarm_with_nan_params(vehicle):
    c, _, _ = vehicle
    assert c.command(m.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN) == m.MAV_RESULT_TEMPORARILY_REJECTED
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1, NAN, NAN, NAN, NAN, NAN, NAN) == m.MAV_RESULT_ACCEPTED
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED  # a duplicate changes nothing
    c.recv(["HEARTBEAT"], cond=lambda h: h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
    assert c.command(m.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN) == m.MAV_RESULT_ACCEPTED
    c.recv(["EXTENDED_SYS_STATE"], cond=lambda e: e.landed_state == m.MAV_LANDED_STATE_IN_AIR, timeout=20)
    c.wait_text("takeoff complete")
    pos = c.recv(["GLOBAL_POSITION_INT"])
    assert 2.0 < pos.relative_alt / 1000 < 3.0  # MIS_TAKEOFF_ALT default 2.5 m
    assert c.command(m.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN) == m.MAV_RESULT_DENIED
    c.wait_text("already flying")
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 0) == m.MAV_RESULT_DENIED  # not in the air
    c.wait_text("in the air")
    assert c.command(m.MAV_CMD_NAV_LAND, 0, 0, 0, NAN, NAN, NAN, NAN) == m.MAV_RESULT_ACCEPTED
    c.recv(["HEARTBEAT"], cond=lambda h: h.custom_mode == (4 << 16) | (6 << 24))  # AUTO.LAND
    c.wait_text("disarmed after landing")
    c.recv(["HEARTBEAT"], cond=lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)


def test_mode_changes_unknown_commands_and_force_disarm(vehicle):
    c, _, _ = vehicle
    base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert c.command(m.MAV_CMD_DO_SET_MODE, base, 4, 4) == m.MAV_RESULT_ACCEPTED  # MISSION while disarmed, as PX4
    c.recv(["HEARTBEAT"], cond=lambda h: h.custom_mode == (4 << 16) | (4 << 24))
    assert c.command(m.MAV_CMD_DO_SET_MODE, base, 4, 3) == m.MAV_RESULT_ACCEPTED  # back to HOLD
    c.recv(["HEARTBEAT"], cond=lambda h: h.custom_mode == (4 << 16) | (3 << 24))
    assert c.command(m.MAV_CMD_DO_SET_MODE, base, 6, 0) == m.MAV_RESULT_DENIED  # offboard: not yet
    c.wait_text("offboard")
    assert c.command(m.MAV_CMD_DO_SET_MODE, base, 1, 0) == m.MAV_RESULT_DENIED  # MANUAL: not flown here
    assert c.command(m.MAV_CMD_DO_SET_MODE, 0, 4, 3) == m.MAV_RESULT_DENIED  # not a custom mode
    assert c.command(31337) == m.MAV_RESULT_UNSUPPORTED
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert c.command(m.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 4.0) == m.MAV_RESULT_ACCEPTED  # 4 m (MAVProxy)
    c.recv(["EXTENDED_SYS_STATE"], cond=lambda e: e.landed_state == m.MAV_LANDED_STATE_IN_AIR, timeout=20)
    assert c.command(m.MAV_CMD_DO_SET_MODE, base | 128, 4, 5) == m.MAV_RESULT_ACCEPTED  # RTL
    c.recv(["HEARTBEAT"], cond=lambda h: h.custom_mode == (4 << 16) | (5 << 24))
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196) == m.MAV_RESULT_ACCEPTED  # kill in flight
    c.recv(["HEARTBEAT"], cond=lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
    # force-arm with the 21196 magic through pymavlink (MAVSDK 4.1.0's arm_force force-disarms); the refusal of a
    # plain arm in the air is tested in-process (test_commander), where the fall cannot race the command
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196) == m.MAV_RESULT_ACCEPTED
    c.recv(["HEARTBEAT"], cond=lambda h: h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)


def test_malformed_and_misaddressed_traffic_is_survived(vehicle):
    c, _, _ = vehicle
    sock = c.conn.port
    addr = next(iter(c.conn.clients))  # the autopilot's address, as pymavlink's udpin saw it
    for junk in (b"\xfd\x09\x00\x00\x00\xff\xbe\x4c\x00\x00garbage", b"\x00" * 300, os.urandom(64), b"\xfd"):
        sock.sendto(junk, addr)
    c.conn.mav.command_long_send(42, 1, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)  # other vehicle
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 0) == m.MAV_RESULT_ACCEPTED  # still answering
    hb = c.recv(["HEARTBEAT"])
    assert not hb.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED  # the command for vehicle 42 was ignored
