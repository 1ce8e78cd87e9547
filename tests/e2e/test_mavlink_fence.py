"""Geofence and rally points with pymavlink against the real processes: ITEM and ITEM_INT uploads, download, clear
by type, staging on error; lockstep flights into the fence (GF_ACTION hold, the default, and return) with the
STATUSTEXT reports, and RTL to the closest rally point."""

import math
import time

import pytest

from tests.support.mavlink import (
    _set,
    _wp,
    download,
    fence_square,
    fence_vertex,
    m,
    rally_point,
    upload,
)

FENCE, RALLY = m.MAV_MISSION_TYPE_FENCE, m.MAV_MISSION_TYPE_RALLY
HOLD = (4 << 16) | (3 << 24)
RTL = (4 << 16) | (5 << 24)


def _circle(seq, n, e, radius, command=m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION):
    return fence_vertex(seq, n, e, 0, command) | {"param1": float(radius)}


def test_fence_and_rally_transfers_item_and_item_int_clear_and_staging(client):
    c = client
    square = fence_square(25.0)
    assert upload(c, square, mission_type=FENCE) == (m.MAV_MISSION_ACCEPTED, 4)
    got = download(c, mission_type=FENCE)
    assert [(g.command, g.frame, g.x, g.y, g.param1) for g in got] == [
        (s["command"], s["frame"], s["x"], s["y"], 4.0) for s in square
    ]
    mixed = [*fence_square(3.0, command=m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION), _circle(4, 0.0, 0.0, 40.0)]
    assert upload(c, mixed, use_float=True, mission_type=FENCE) == (m.MAV_MISSION_ACCEPTED, 5)
    got = download(c, use_float=True, mission_type=FENCE)
    assert [g.command for g in got] == [x["command"] for x in mixed] and got[4].param1 == 40.0
    assert all(abs(g.x - x["x"] * 1e-7) < 1e-5 and abs(g.y - x["y"] * 1e-7) < 1e-5 for g, x in zip(got, mixed))
    # staging: a refused upload (a 4-vertex polygon with 3 vertices; a waypoint) leaves the stored fence
    assert upload(c, fence_square(10.0)[:3], mission_type=FENCE)[0] == m.MAV_MISSION_INVALID
    c.wait_text("fence refused: polygon at item 0 incomplete")
    assert upload(c, [_wp(0, 1, 1, 2.0)], mission_type=FENCE)[0] == m.MAV_MISSION_UNSUPPORTED
    assert [g.command for g in download(c, mission_type=FENCE)] == [x["command"] for x in mixed]
    rally = [rally_point(0, 10.0, 5.0, 12.0), rally_point(1, -20.0, 0.0)]
    assert upload(c, rally, mission_type=RALLY) == (m.MAV_MISSION_ACCEPTED, 2)
    assert [(g.x, g.y, g.z) for g in download(c, mission_type=RALLY)] == [(r["x"], r["y"], r["z"]) for r in rally]
    # clear: the fence alone, then everything
    c.conn.mav.mission_clear_all_send(1, 1, FENCE)
    ack = c.recv(["MISSION_ACK"], cond=lambda a: a.mission_type == FENCE)
    assert ack.type == m.MAV_MISSION_ACCEPTED
    assert download(c, mission_type=FENCE) == [] and len(download(c, mission_type=RALLY)) == 2
    c.conn.mav.mission_clear_all_send(1, 1, m.MAV_MISSION_TYPE_ALL)
    assert c.recv(["MISSION_ACK"], cond=lambda a: a.mission_type == m.MAV_MISSION_TYPE_ALL).type == 0
    assert download(c, mission_type=RALLY) == []


def _fly_north(c, north):
    assert upload(c, [_wp(0, north, 0.0, 3.0)])[0] == m.MAV_MISSION_ACCEPTED
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert c.command(m.MAV_CMD_DO_SET_MODE, 1, 4, 4) == m.MAV_RESULT_ACCEPTED


def _at_rest(c, seconds=1.5, timeout=40.0):
    """The first LOCAL_POSITION_NED after the vehicle has moved slower than 0.1 m/s for ``seconds`` of its own
    clock (time_boot_ms): a turning point of a swing is a moment of rest, not a rest."""
    since = None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        p = c.recv(["LOCAL_POSITION_NED"], timeout=timeout)
        if math.hypot(p.vx, p.vy) >= 0.1:
            since = None
            continue
        since = p.time_boot_ms if since is None else since
        if p.time_boot_ms - since >= seconds * 1000:
            return p
    raise AssertionError(f"not at rest for {seconds} s within {timeout} s")


def test_flying_into_the_fence_holds_there_with_px4s_default_action(client):
    c = client
    assert upload(c, [_circle(0, 0.0, 0.0, 8.0)], mission_type=FENCE)[0] == m.MAV_MISSION_ACCEPTED
    _fly_north(c, 20.0)
    c.wait_text("Geofence violated", timeout=60)
    c.wait_text("Failsafe activated: geofence violated, holding")
    c.recv(["HEARTBEAT"], cond=lambda h: h.custom_mode == HOLD)
    # it stops from cruise speed (5 m/s: about 3 m beyond the fence), swings back past the point where the hold
    # began (about 0.35 m inside, a moment of rest at the turn) and settles there, at the fence
    p = _at_rest(c)
    assert 7.8 < math.hypot(p.x, p.y) < 8.5
    assert c.recv(["HEARTBEAT"]).base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED


def test_gf_action_return_lands_at_the_closer_rally_point(client):
    c = client
    assert _set(c, "GF_ACTION", 3, m.MAV_PARAM_TYPE_INT32)[0] == 3
    assert upload(c, [_circle(0, 0.0, 0.0, 12.0)], mission_type=FENCE)[0] == m.MAV_MISSION_ACCEPTED
    assert upload(c, [rally_point(0, 8.0, 4.0)], mission_type=RALLY)[0] == m.MAV_MISSION_ACCEPTED
    _fly_north(c, 25.0)
    c.wait_text("Failsafe activated: geofence violated, returning", timeout=60)
    c.recv(["HEARTBEAT"], cond=lambda h: h.custom_mode == RTL)
    c.wait_text("rally point reached, landing", timeout=60)
    c.wait_text("disarmed after landing", timeout=60)
    p = c.recv(["LOCAL_POSITION_NED"])
    assert math.hypot(p.x - 8.0, p.y - 4.0) < 0.7 and p.z > -0.2


LAND = (4 << 16) | (6 << 24)


@pytest.mark.parametrize("action", [0, 1, 4, 5])
def test_each_other_gf_action_in_a_lockstep_flight(client, action):
    """0 none: flies on silently; 1 warning: reports and flies on; 4 terminate: motors off, disarmed; 5 land."""
    c = client
    assert _set(c, "GF_ACTION", action, m.MAV_PARAM_TYPE_INT32)[0] == action
    assert upload(c, [_circle(0, 0.0, 0.0, 6.0)], mission_type=FENCE)[0] == m.MAV_MISSION_ACCEPTED
    _fly_north(c, 12.0)
    if action in (0, 1):
        c.wait_text("mission finished", timeout=60)  # reached the waypoint 6 m outside the fence
        assert ("Geofence violated" in c.texts) == (action == 1) and not any("Failsafe" in t for t in c.texts)
        p = c.recv(["LOCAL_POSITION_NED"])
        assert p.x > 11.0
        return
    c.wait_text("Geofence violated", timeout=60)
    if action == 4:
        c.wait_text("Failsafe activated: geofence violated, terminating")
        c.recv(["HEARTBEAT"], cond=lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
        c.recv(["LOCAL_POSITION_NED"], timeout=20, cond=lambda p: p.z > -0.05)  # it fell
        return
    c.wait_text("Failsafe activated: geofence violated, landing")
    c.recv(["HEARTBEAT"], cond=lambda h: h.custom_mode == LAND)
    c.wait_text("disarmed after landing", timeout=60)
    p = c.recv(["LOCAL_POSITION_NED"])
    assert 6.0 < math.hypot(p.x, p.y) < 10.0 and p.z > -0.2  # landed where the breach stopped it


def test_an_inclusion_fence_leaving_home_outside_clears_the_prearm_bit_and_arming_is_refused(client):
    """What SYS_STATUS reports as armable is what arming does (GF_ACTION 2, PX4 SITL's default)."""
    c = client
    prearm = m.MAV_SYS_STATUS_PREARM_CHECK
    assert upload(c, [_circle(0, 50.0, 0.0, 10.0)], mission_type=FENCE)[0] == m.MAV_MISSION_ACCEPTED
    c.recv(["SYS_STATUS"], cond=lambda s: not s.onboard_control_sensors_health & prearm, timeout=10)
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) != m.MAV_RESULT_ACCEPTED
    c.wait_text("arming refused: vehicle outside geofence")
    c.conn.mav.mission_clear_all_send(1, 1, FENCE)
    assert c.recv(["MISSION_ACK"], cond=lambda a: a.mission_type == FENCE).type == m.MAV_MISSION_ACCEPTED
    c.recv(["SYS_STATUS"], cond=lambda s: s.onboard_control_sensors_health & prearm, timeout=10)
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
