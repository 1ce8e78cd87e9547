"""Offboard control with a real client (pymavlink): the setpoint stream, attitude targets driving the ASMC,
position targets, invalid setpoints, and loss of the stream."""

import math
import time

import pytest

from autopilot.common.rotations import quat_from_euler_zyx
from tests.support.mavlink import NAN, _start, m

HOVER = 9.81 / 18.6
OFFBOARD = 6 << 16
HOLD = (4 << 16) | (3 << 24)


def _stream(c, seconds, send, until=None):
    """Send a setpoint every 50 ms for ``seconds`` (or until ``until(msg)`` holds); returns the last match."""
    deadline = time.monotonic() + seconds
    next_send = 0.0
    while time.monotonic() < deadline:
        if time.monotonic() >= next_send:
            send()
            next_send = time.monotonic() + 0.05
        msg = c.conn.recv_match(blocking=True, timeout=0.02)
        if msg is not None and msg.get_type() == "STATUSTEXT":
            c.texts.append(msg.text)
        if msg is not None and until is not None and until(msg):
            return msg
    return None


def _attitude(c, roll_deg, thrust=HOVER, mask=0x07):
    q = quat_from_euler_zyx(math.radians(roll_deg), 0.0, math.radians(90.0))
    return lambda: c.conn.mav.set_attitude_target_send(0, 1, 1, mask, list(q), 0.0, 0.0, 0.0, thrust)


@pytest.fixture
def flying(procs):
    c = _start(procs)
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert c.command(m.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN) == m.MAV_RESULT_ACCEPTED
    c.wait_text("takeoff complete")
    yield c
    c.close()


def test_offboard_needs_a_stream_first(flying):
    c = flying
    assert c.command(m.MAV_CMD_DO_SET_MODE, 1, 6, 0) == m.MAV_RESULT_DENIED
    c.wait_text("no setpoint stream")


def test_attitude_setpoints_reach_the_commanded_roll_then_loss_falls_back_to_hold(flying):
    c = flying
    _stream(c, 0.5, _attitude(c, 0.0))
    c.conn.mav.command_long_send(1, 1, m.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)
    ack = _stream(c, 3.0, _attitude(c, 0.0), until=lambda x: x.get_type() == "COMMAND_ACK")
    assert ack is not None and ack.result == m.MAV_RESULT_ACCEPTED
    hb = _stream(c, 3.0, _attitude(c, 8.0), until=lambda x: x.get_type() == "HEARTBEAT" and x.custom_mode == OFFBOARD)
    assert hb is not None
    att = _stream(
        c, 6.0, _attitude(c, 8.0), until=lambda x: x.get_type() == "ATTITUDE" and abs(math.degrees(x.roll) - 8.0) < 0.5
    )
    assert att is not None, "never reached the commanded roll"
    # the shaped target is reported too
    tgt = _stream(c, 2.0, _attitude(c, 8.0), until=lambda x: x.get_type() == "ATTITUDE_TARGET")
    assert tgt is not None
    # invalid setpoints are refused and do not keep the stream alive
    bad = lambda: c.conn.mav.set_attitude_target_send(0, 1, 1, 0x07, [0.0, 0.0, 0.0, 0.0], 0, 0, 0, HOVER)  # noqa: E731
    _stream(c, 0.3, bad)
    assert any("quaternion" in t for t in c.texts)
    c.recv(["HEARTBEAT"], timeout=5, cond=lambda h: h.custom_mode == HOLD)  # COM_OF_LOSS_T = 1 s
    c.wait_text("offboard setpoints lost")


def test_position_setpoints(flying):
    c = flying

    def goto():
        c.conn.mav.set_position_target_local_ned_send(
            0, 1, 1, m.MAV_FRAME_LOCAL_NED, 2552, 2.0, -1.0, -3.0, 0, 0, 0, 0, 0, 0, 0.0, 0
        )  # MAVSDK's mask

    _stream(c, 0.5, goto)
    c.conn.mav.command_long_send(1, 1, m.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)
    pos = _stream(
        c,
        25.0,
        goto,
        until=lambda x: x.get_type() == "LOCAL_POSITION_NED" and math.dist((x.x, x.y, x.z), (2.0, -1.0, -3.0)) < 0.3,
    )
    assert pos is not None, "did not reach the position setpoint"

    def body():
        args = (0, 1, 1, m.MAV_FRAME_BODY_NED, 2552, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0)
        c.conn.mav.set_position_target_local_ned_send(*args)

    _stream(c, 0.3, body)
    assert any("frame" in t for t in c.texts)
