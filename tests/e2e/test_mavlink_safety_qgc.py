"""Ground-station link loss, and QGroundControl's connect sequence replayed with pymavlink.

QGC itself cannot run here (no display); the replay covers what QGC asks at connect (AUTOPILOT_VERSION,
parameters via compid 0, mission download, standard modes). The manual check is in docs/px4-compatibility.md §8.
"""

import time

from tests.support.mavlink import MISSION, NAN, _set, _start, download, fence_square, m, rally_point, upload

RTL = (4 << 16) | (5 << 24)


def _gcs_heartbeat(c):
    c.conn.mav.heartbeat_send(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, m.MAV_STATE_ACTIVE)


def test_gcs_link_loss_triggers_rtl(procs):
    c = _start(procs)
    try:
        _gcs_heartbeat(c)
        assert _set(c, "COM_DL_LOSS_T", 2.0)[0] == 2.0
        assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
        assert c.command(m.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN) == m.MAV_RESULT_ACCEPTED
        deadline = time.monotonic() + 30
        while not any("takeoff complete" in t for t in c.texts):  # keep the link alive while climbing
            assert time.monotonic() < deadline
            _gcs_heartbeat(c)
            t_beat = time.monotonic() + 0.5
            while time.monotonic() < t_beat:
                msg = c.conn.recv_match(blocking=True, timeout=0.1)
                if msg is not None and msg.get_type() == "STATUSTEXT":
                    c.texts.append(msg.text)
        t_stop = time.monotonic()  # now the ground station goes silent
        c.recv(["HEARTBEAT"], timeout=10, cond=lambda h: h.custom_mode == RTL)
        assert time.monotonic() - t_stop > 1.5  # not before COM_DL_LOSS_T
        c.wait_text("ground station lost")
        _gcs_heartbeat(c)
        c.wait_text("regained")
    finally:
        c.close()


def test_qgc_connect_sequence(procs):
    c = _start(procs)
    try:
        # 1. QGC asks for AUTOPILOT_VERSION (REQUEST_MESSAGE, with the older 520 as fallback)
        assert c.command(m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == m.MAV_RESULT_ACCEPTED
        v = c.recv(["AUTOPILOT_VERSION"])
        assert v.capabilities & m.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        assert v.capabilities & m.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        fence_and_rally = m.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | m.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        assert v.capabilities & fence_and_rally == fence_and_rally  # so QGC's plan manager loads all three
        # 2. standard modes: QGC requests every AVAILABLE_MODES (param2 0) and names the modes from them
        assert c.command(m.MAV_CMD_REQUEST_MESSAGE, 435, 0) == m.MAV_RESULT_ACCEPTED
        first = c.recv_beyond_common(["AVAILABLE_MODES"])
        assert first.mode_index == 1 and first.number_modes >= 6
        # 3. all parameters, addressed to compid 0
        c.conn.mav.param_request_list_send(1, 0)
        first = c.recv(["PARAM_VALUE"])
        got = {first.param_index}
        while len(got) < first.param_count:
            got.add(c.recv(["PARAM_VALUE"], timeout=5).param_index)
        # 4. QGC's plan manager downloads the mission, then the geofence, then the rally points (the last two
        # because of the capability bits): empty, then after uploads
        for mtype in (m.MAV_MISSION_TYPE_MISSION, m.MAV_MISSION_TYPE_FENCE, m.MAV_MISSION_TYPE_RALLY):
            assert download(c, mission_type=mtype) == []
        fence, rally = fence_square(30.0), [rally_point(0, 10.0, 5.0), rally_point(1, -8.0, 0.0)]
        assert upload(c, MISSION)[0] == m.MAV_MISSION_ACCEPTED
        assert upload(c, fence, mission_type=m.MAV_MISSION_TYPE_FENCE)[0] == m.MAV_MISSION_ACCEPTED
        assert upload(c, rally, mission_type=m.MAV_MISSION_TYPE_RALLY)[0] == m.MAV_MISSION_ACCEPTED
        assert len(download(c)) == len(MISSION)
        got = download(c, mission_type=m.MAV_MISSION_TYPE_FENCE)
        assert [(i.command, i.x, i.y, i.param1) for i in got] == [(f["command"], f["x"], f["y"], 4.0) for f in fence]
        got = download(c, mission_type=m.MAV_MISSION_TYPE_RALLY)
        assert [(i.command, i.x, i.y, i.z, i.mission_type) for i in got] == [
            (r["command"], r["x"], r["y"], r["z"], m.MAV_MISSION_TYPE_RALLY) for r in rally
        ]
        # 5. home position via the command QGC and MAVProxy use (target component 0)
        assert c.command(m.MAV_CMD_GET_HOME_POSITION, target_component=0) == m.MAV_RESULT_ACCEPTED
        c.recv(["HOME_POSITION"])
    finally:
        c.close()


def test_change_speed_and_reposition(procs):
    import math

    c = _start(procs)
    try:
        assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
        assert c.command(m.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN) == m.MAV_RESULT_ACCEPTED
        c.wait_text("takeoff complete")
        assert c.command(m.MAV_CMD_DO_CHANGE_SPEED, 1, 1.0, -1, 0) == m.MAV_RESULT_ACCEPTED
        lat = round((47.397742 + 6.0 / 111194.9) * 1e7)
        lon = round(8.545594 * 1e7)
        c.conn.mav.command_int_send(
            1, 1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_DO_REPOSITION, 0, 0, NAN, 1, 0, NAN, lat, lon, 3.0
        )
        assert c.recv(["COMMAND_ACK"], cond=lambda a: a.command == m.MAV_CMD_DO_REPOSITION).result == 0
        fastest = 0.0
        while True:
            p = c.recv(["LOCAL_POSITION_NED"], timeout=60)
            fastest = max(fastest, math.hypot(p.vx, p.vy))
            if math.dist((p.x, p.y, p.z), (6.0, 0.0, -3.0)) < 0.3:
                break
        assert 0.5 < fastest < 1.3  # the 1 m/s cruise limit held (K3/K4 steady state, small overshoot)
        c.conn.mav.param_request_read_send(1, 1, b"MPC_XY_CRUISE", -1)
        v = c.recv(["PARAM_VALUE"], cond=lambda x: x.param_id.startswith("MPC_XY"))
        assert v.param_value == 5.0  # a temporary limit: the configured cruise speed (PX4 SITL's) is unchanged
    finally:
        c.close()


def test_signing_ignores_unsigned_commands(procs):
    import pytest as _pytest

    from tests.support.mavlink import Client
    from tests.support.procs import autopilot_args, free_port, sim_args, udp_port

    key = bytes(range(32))
    zp, up = free_port(), udp_port()
    procs.start("sim", sim_args(zp, "--speed", "3", "--duration", "120", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"udpout:127.0.0.1:{up}", "--signing-key", key.hex()))
    c = Client(up)
    try:
        hb = c.recv(["HEARTBEAT"], timeout=30)
        assert hb.get_msgbuf()[2] & 0x01  # MAVLINK_IFLAG_SIGNED: the vehicle signs what it sends
        prearm = m.MAV_SYS_STATUS_PREARM_CHECK
        c.recv(["SYS_STATUS"], timeout=30, cond=lambda s: s.onboard_control_sensors_health & prearm)
        with _pytest.raises(AssertionError):  # unsigned arm: ignored, no ACK
            c.conn.mav.command_long_send(1, 1, m.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            c.recv(["COMMAND_ACK"], timeout=2)
        c.conn.setup_signing(key, sign_outgoing=True)
        assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    finally:
        c.close()


def test_tcpin_endpoint(procs):
    from autopilot.common.mavlink_dialect import mavutil
    from tests.support.procs import autopilot_args, free_port, sim_args

    zp, tp = free_port(), free_port()
    procs.start("sim", sim_args(zp, "--speed", "2", "--duration", "120", "--no-figure"))
    ap = procs.start("autopilot", autopilot_args(zp, "--mavlink", f"tcpin:127.0.0.1:{tp}"))
    time.sleep(2.0)
    assert ap.popen.poll() is None, ap.output()  # listening, not crashed, before any client
    conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{tp}", source_system=255, source_component=190)
    try:
        hb = conn.wait_heartbeat(timeout=20)
        assert hb is not None and hb.autopilot == m.MAV_AUTOPILOT_PX4
        conn.mav.command_long_send(
            1, 1, m.MAV_CMD_REQUEST_MESSAGE, 0, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0
        )
        assert conn.recv_match(type="AUTOPILOT_VERSION", blocking=True, timeout=10) is not None
    finally:
        conn.close()
