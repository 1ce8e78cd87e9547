"""Mission protocol with a real client (pymavlink) against the real processes: upload, download, clear, set
current, refusals that keep the old mission, and flying a mission with progress reports."""

import math

from tests.support.mavlink import MISSION, NAN, _wp, download, m, upload


def _same(a, b):
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def test_upload_download_round_trip_field_by_field(client):
    c = client
    assert upload(c, MISSION) == (m.MAV_MISSION_ACCEPTED, len(MISSION))
    got = download(c)
    assert len(got) == len(MISSION)
    for want, item in zip(MISSION, got):
        for k, v in want.items():
            if k == "current":
                continue
            assert _same(getattr(item, k), v), (want["seq"], k, getattr(item, k), v)
    cur = c.recv(["MISSION_CURRENT"])
    assert cur.total == len(MISSION) and cur.mission_state == m.MISSION_STATE_NOT_STARTED
    v = c.command(m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert v == m.MAV_RESULT_ACCEPTED
    assert c.recv(["AUTOPILOT_VERSION"]).capabilities & m.MAV_PROTOCOL_CAPABILITY_MISSION_INT


def test_refused_uploads_leave_the_old_mission(client):
    c = client
    assert upload(c, MISSION[:2])[0] == m.MAV_MISSION_ACCEPTED
    servo = dict(MISSION[3], command=m.MAV_CMD_DO_SET_SERVO, seq=1)
    assert upload(c, [MISSION[0], servo])[0] == m.MAV_MISSION_UNSUPPORTED
    body = dict(_wp(1, 1, 1, 2.0), frame=m.MAV_FRAME_BODY_FRD)
    assert upload(c, [MISSION[0], body])[0] == m.MAV_MISSION_UNSUPPORTED_FRAME
    bad_lat = dict(_wp(1, 1, 1, 2.0), x=950_000_000)
    assert upload(c, [MISSION[0], bad_lat])[0] == m.MAV_MISSION_INVALID_PARAM5_X
    assert upload(c, MISSION, mission_type=m.MAV_MISSION_TYPE_FENCE)[0] == m.MAV_MISSION_UNSUPPORTED  # waypoints
    got = download(c)
    assert [g.x for g in got] == [MISSION[0]["x"], MISSION[1]["x"]]  # still the first mission


def test_out_of_order_item_is_re_requested(client):
    c = client
    c.conn.mav.mission_count_send(1, 1, 2, 0)
    assert c.recv(["MISSION_REQUEST_INT"]).seq == 0
    it = MISSION[1]
    c.conn.mav.mission_item_int_send(
        1, 1, 1, it["frame"], it["command"], 0, 1, 0, 0.5, 0, NAN, it["x"], it["y"], it["z"], 0
    )
    assert c.recv(["MISSION_REQUEST_INT"]).seq == 0  # asks again for the one it needs
    assert c.recv(["MISSION_REQUEST_INT"], timeout=2).seq == 0  # and keeps asking (250 ms retry)


def test_float_items_in_local_ned_and_clear_all(client):
    c = client
    local = [
        dict(
            seq=i,
            frame=m.MAV_FRAME_LOCAL_NED,
            command=m.MAV_CMD_NAV_WAYPOINT,
            current=int(i == 0),
            autocontinue=1,
            param1=0.0,
            param2=0.5,
            param3=0.0,
            param4=0.0,
            x=x,
            y=y,
            z=-1.0,
        )
        for i, (x, y) in enumerate(((0, 0), (50_000, 0), (50_000, 50_000)))
    ]  # m × 1e4
    assert upload(c, local, use_float=True)[0] == m.MAV_MISSION_ACCEPTED
    got = download(c, use_float=True)
    assert [(g.frame, round(g.x, 3), round(g.y, 3), g.z) for g in got] == [
        (1, 0.0, 0.0, -1.0),
        (1, 5.0, 0.0, -1.0),
        (1, 5.0, 5.0, -1.0),
    ]
    c.conn.mav.mission_clear_all_send(1, 1, m.MAV_MISSION_TYPE_ALL)
    assert c.recv(["MISSION_ACK"]).type == m.MAV_MISSION_ACCEPTED
    assert download(c) == []


def test_set_current_by_message_and_command(client):
    c = client
    upload(c, MISSION)
    c.conn.mav.mission_set_current_send(1, 1, 2)
    c.recv(["MISSION_CURRENT"], cond=lambda x: x.seq == 2)
    assert c.command(m.MAV_CMD_DO_SET_MISSION_CURRENT, 1) == m.MAV_RESULT_ACCEPTED
    c.recv(["MISSION_CURRENT"], cond=lambda x: x.seq == 1)
    assert c.command(m.MAV_CMD_DO_SET_MISSION_CURRENT, 99) == m.MAV_RESULT_DENIED


def test_fly_a_mission_with_progress_then_land_and_disarm(client):
    c = client
    items = [
        _wp(0, 0, 0, 2.0),
        _wp(1, 4, 0, 2.0, p=(1.0, 0.5, 0.0, 90.0)),  # hold 1 s, face east
        dict(_wp(2, 4, 3, 0.0), command=m.MAV_CMD_NAV_LAND),
    ]
    assert upload(c, items)[0] == m.MAV_MISSION_ACCEPTED
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert c.command(m.MAV_CMD_MISSION_START, 0, 0) == m.MAV_RESULT_ACCEPTED
    reached, mode = [], None
    while len(reached) < 3:
        msg = c.recv(["MISSION_ITEM_REACHED", "HEARTBEAT"], timeout=40)
        if msg.get_type() == "HEARTBEAT":
            mode = msg.custom_mode  # the mode flown until touchdown (a 1 Hz heartbeat after it may follow the disarm)
        else:
            reached.append(msg.seq)
    assert reached == [0, 1, 2]
    # like PX4: the LAND item is flown in AUTO.MISSION and is reached on touchdown, so a client's "mission
    # finished" means on the ground
    assert mode == (4 << 16) | (4 << 24)
    assert abs(c.recv(["LOCAL_POSITION_NED"]).z) < 0.1
    c.recv(["MISSION_CURRENT"], cond=lambda x: x.mission_state == m.MISSION_STATE_COMPLETE)
    c.wait_text("disarmed after landing", timeout=40)
    pos = c.recv(["LOCAL_POSITION_NED"])
    assert math.hypot(pos.x - 4.0, pos.y - 3.0) < 0.5 and abs(pos.z) < 0.05


def test_nothing_may_follow_a_land_item(client):
    c = client
    items = [dict(_wp(0, 4, 3, 0.0), command=m.MAV_CMD_NAV_LAND), _wp(1, 0, 0, 2.0)]
    assert upload(c, items)[0] == m.MAV_MISSION_INVALID
    c.wait_text("LAND must be the last")
