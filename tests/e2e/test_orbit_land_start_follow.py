"""DO_ORBIT, DO_LAND_START and follow-target with a real pymavlink client against the real processes (lockstep,
3× speed): the radius error and speed over an orbit lap, a changed orbit, a mission's landing sequence flown on
DO_LAND_START, a moving FOLLOW_TARGET target followed and then lost."""

import math
import time

import pytest

from tests.support.mavlink import HOME, NAN, _set, _wp, item, m, upload

ORBIT = (3 << 16) | (1 << 24)  # POSCTL.ORBIT
FOLLOW = (4 << 16) | (8 << 24)  # AUTO.FOLLOW_TARGET
MISSION = (4 << 16) | (4 << 24)
M_PER_DEG = 111194.9


def _ne(lat_e7, lon_e7):
    return (
        (lat_e7 * 1e-7 - HOME[0]) * M_PER_DEG,
        (lon_e7 * 1e-7 - HOME[1]) * M_PER_DEG * math.cos(math.radians(HOME[0])),
    )


def _take_off(c, altitude=None):
    if altitude is not None:
        _set(c, "MIS_TAKEOFF_ALT", altitude)
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert c.command(m.MAV_CMD_NAV_TAKEOFF, NAN, 0, 0, NAN, NAN, NAN, NAN) == m.MAV_RESULT_ACCEPTED
    c.wait_text("takeoff complete", 40)


def _orbit_int(c, lat_e7, lon_e7, radius, speed, alt=NAN):
    c.conn.mav.command_int_send(
        1,
        1,
        m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        m.MAV_CMD_DO_ORBIT,
        0,
        0,
        radius,
        speed,
        NAN,
        NAN,
        lat_e7,
        lon_e7,
        alt,
    )
    return c.recv(["COMMAND_ACK"], cond=lambda a: a.command == m.MAV_CMD_DO_ORBIT).result


def test_orbit_holds_radius_and_speed_over_a_lap_and_a_second_command_changes_it(client):
    c = client
    assert _orbit_int(c, 0, 0, 5.0, 2.0) == m.MAV_RESULT_TEMPORARILY_REJECTED  # on the ground
    c.wait_text("orbit refused: not flying")
    _take_off(c, 3.0)
    here = c.recv(["GLOBAL_POSITION_INT"])
    assert _orbit_int(c, here.lat, here.lon, 5.0, 2.0) == m.MAV_RESULT_ACCEPTED
    c.recv(["HEARTBEAT"], cond=lambda h: h.custom_mode == ORBIT)
    st = c.recv(["ORBIT_EXECUTION_STATUS"])
    assert st.radius == 5.0 and st.frame == m.MAV_FRAME_GLOBAL and (st.x, st.y) == (here.lat, here.lon)
    cn, ce = _ne(here.lat, here.lon)
    # out to the circle, then settle for 10 s of simulated time
    t0 = c.recv(
        ["GLOBAL_POSITION_INT"],
        timeout=30,
        cond=lambda g: abs(math.hypot(*(a - b for a, b in zip(_ne(g.lat, g.lon), (cn, ce)))) - 5) < 0.5,
    ).time_boot_ms
    c.recv(["GLOBAL_POSITION_INT"], timeout=30, cond=lambda g: g.time_boot_ms > t0 + 10_000)
    lap_ms = 2 * math.pi * 5.0 / 2.0 * 1000
    radii, speeds, swept, last = [], [], 0.0, None
    start = None
    while True:
        g = c.recv(["GLOBAL_POSITION_INT"])
        start = start if start is not None else g.time_boot_ms
        if g.time_boot_ms - start > lap_ms:
            break
        n, e = _ne(g.lat, g.lon)
        radii.append(math.hypot(n - cn, e - ce))
        speeds.append(math.hypot(g.vx, g.vy) / 100)
        b = math.atan2(e - ce, n - cn)
        swept += 0.0 if last is None else math.remainder(b - last, 2 * math.pi)
        last = b
    err = max(abs(r - 5.0) for r in radii)
    assert err < 0.4, f"radius error {err:.2f} m"
    assert abs(sum(speeds) / len(speeds) - 2.0) < 0.2
    assert swept > 0.9 * 2 * math.pi  # a lap, clockwise (positive radius)
    assert _orbit_int(c, here.lat, here.lon, -3.0, NAN) == m.MAV_RESULT_ACCEPTED  # same speed, 3 m, anticlockwise
    c.recv(["ORBIT_EXECUTION_STATUS"], cond=lambda s: s.radius == -3.0)
    assert c.recv(["HEARTBEAT"]).custom_mode == ORBIT
    assert c.command(m.MAV_CMD_DO_SET_MODE, 1, 4, 3) == m.MAV_RESULT_ACCEPTED  # hold: the status stream stops
    c.recv(["HEARTBEAT"], cond=lambda h: h.custom_mode != ORBIT)
    c.drain()
    time.sleep(1.0)
    c.drain()
    with pytest.raises(AssertionError, match=r"no \['ORBIT_EXECUTION_STATUS'\]"):
        c.recv(["ORBIT_EXECUTION_STATUS"], timeout=1.5)


def _item(seq, command, frame=m.MAV_FRAME_MISSION):
    return item(seq, frame, command)


def test_land_start_flies_the_landing_sequence_and_a_mission_without_one_is_cancelled(client):
    c = client
    assert c.command(m.MAV_CMD_DO_LAND_START) == 6  # MAV_RESULT_CANCELLED: no mission, no landing
    c.wait_text("planned mission landing not available")
    far = _wp(1, 40, 0, 3.0)
    land = _wp(4, 6, 6, 0.0, cmd=m.MAV_CMD_NAV_LAND)
    items = [_wp(0, 0, 0, 3.0), far, _item(2, m.MAV_CMD_DO_LAND_START), _wp(3, 6, 6, 3.0), land]
    assert upload(c, items)[0] == m.MAV_MISSION_ACCEPTED
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert c.command(m.MAV_CMD_MISSION_START) == m.MAV_RESULT_ACCEPTED
    c.recv(["MISSION_CURRENT"], timeout=30, cond=lambda mc: mc.seq == 1)  # on the way to the far waypoint
    c.recv(["LOCAL_POSITION_NED"], timeout=30, cond=lambda p: p.x > 4.0)
    assert c.command(m.MAV_CMD_DO_LAND_START) == m.MAV_RESULT_ACCEPTED
    c.recv(["MISSION_CURRENT"], timeout=10, cond=lambda mc: mc.seq in (3, 4))
    assert c.recv(["HEARTBEAT"]).custom_mode == MISSION
    reached = c.recv(["MISSION_ITEM_REACHED"], timeout=60, cond=lambda r: r.seq == 4)
    assert reached.seq == 4
    p = c.recv(["LOCAL_POSITION_NED"])
    assert math.hypot(p.x - 6.0, p.y - 6.0) < 1.0 and p.z > -0.2  # landed at the landing sequence's point
    c.recv(["HEARTBEAT"], timeout=20, cond=lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)


def test_follow_target_follows_a_moving_target_and_holds_when_the_stream_stops(client):
    c = client
    _take_off(c)
    assert c.command(m.MAV_CMD_DO_SET_MODE, 1, 4, 8) == m.MAV_RESULT_ACCEPTED
    c.recv(["HEARTBEAT"], cond=lambda h: h.custom_mode == FOLLOW)
    t_start = c.recv(["GLOBAL_POSITION_INT"]).time_boot_ms
    speed = 1.0  # m/s north, in simulated time
    last_sent = 0.0
    g = None
    while True:
        g = c.recv(["GLOBAL_POSITION_INT"])
        north = speed * (g.time_boot_ms - t_start) / 1000
        if time.monotonic() - last_sent > 0.5:  # 2 Hz wall, like a phone's GPS
            last_sent = time.monotonic()
            lat, lon = HOME[0] + north / M_PER_DEG, HOME[1]
            c.conn.mav.follow_target_send(
                g.time_boot_ms,
                3,
                round(lat * 1e7),
                round(lon * 1e7),
                488.0,
                [speed, 0.0, 0.0],
                [0.0] * 3,
                [1.0, 0, 0, 0],
                [0.0] * 3,
                [0.0] * 3,
                0,
            )
        if g.time_boot_ms - t_start > 60_000:
            break
    n, e = _ne(g.lat, g.lon)
    assert abs(g.relative_alt / 1000 - 8.0) < 0.7  # FLW_TGT_HT
    assert abs(math.hypot(north - n, e) - 8.0) < 1.5  # FLW_TGT_DST
    assert north - n > 6.0  # behind it (FLW_TGT_FA 180)
    assert abs(g.vx / 100 - speed) < 0.3  # keeping up
    c.wait_text("follow target lost", 10)  # 3 s (wall) after the last message
    here = _ne(*(lambda x: (x.lat, x.lon))(c.recv(["GLOBAL_POSITION_INT"])))
    t = c.recv(["GLOBAL_POSITION_INT"]).time_boot_ms
    later = c.recv(["GLOBAL_POSITION_INT"], timeout=20, cond=lambda x: x.time_boot_ms > t + 8000)
    assert math.dist(_ne(later.lat, later.lon), here) < 1.5  # holds
    assert c.recv(["HEARTBEAT"]).custom_mode == FOLLOW
