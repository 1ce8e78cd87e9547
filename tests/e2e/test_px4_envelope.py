"""PX4's flight envelope on the default ``px4`` profile, measured with pymavlink against the real processes in
lockstep (docs/px4-compatibility.md §10): a DO_REPOSITION 190 m away (speed, tilt, overshoot), MPC_XY_CRUISE set
in flight, the take-off climb rate, a QGC-like mission (cross-track error, tilt, landing descent time) and the
pre-flight auto-disarm. Every figure is simulated time (time_boot_ms) and is printed in the assertion message."""

import itertools
import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")

from autopilot.control.envelope import EnvelopeParams, landing_speed
from tests.support.mavlink import NAN, Client, _set, _wp, m, upload
from tests.support.procs import autopilot_args, free_port, sim_args, udp_port

ENV = EnvelopeParams()
CRUISE, TILT_MAX, TKO_SPEED = (
    5.0,
    ENV.tilt_max_deg,
    ENV.tko_speed,
)  # PX4 SITL: MPC_XY_CRUISE, ..TILTMAX_AIR, ..TKO_SPEED
# the speed may pass a limit by 10 % after a ramp: the velocity integral (MPC_XY_VEL_I_ACC) takes in the lag of
# the ramp's end, which PX4's trajectory feeds forward, and it carries what it held before the ramp (an estimator
# bias after a long leg) into it (docs/px4-compatibility.md §10)
PEAK = 1.1


def _vehicle(procs, duration: float) -> Client:
    """A fresh simulator + autopilot on the default profile (no --profile), as a PX4 SITL client finds it."""
    zp, up = free_port(), udp_port()
    c = Client(up)
    procs.start("sim", sim_args(zp, "--speed", "6", "--duration", f"{duration:g}", "--no-figure"))
    procs.start("autopilot", autopilot_args(zp, "--mavlink", f"api=udpout:127.0.0.1:{up}"))
    c.recv(["SYS_STATUS"], timeout=60,
           cond=lambda s: s.onboard_control_sensors_health & m.MAV_SYS_STATUS_PREARM_CHECK)  # fmt: skip
    return c


class Track:
    """LOCAL_POSITION_NED and ATTITUDE samples on simulated time."""

    def __init__(self, c: Client) -> None:
        self.c = c
        self.pos: list[tuple[float, float, float, float, float, float, float]] = []  # t, x, y, z, vx, vy, vz
        self.tilt: list[tuple[float, float]] = []  # t, deg

    def until(self, done, timeout: float = 240.0) -> None:
        """Record until ``done(self)`` holds (checked on each position sample)."""
        while True:
            msg = self.c.recv(["LOCAL_POSITION_NED", "ATTITUDE", "HEARTBEAT", "STATUSTEXT"], timeout=timeout)
            if msg.get_type() == "ATTITUDE":
                tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(msg.roll) * math.cos(msg.pitch)))))
                self.tilt.append((msg.time_boot_ms * 1e-3, tilt))
            elif msg.get_type() == "LOCAL_POSITION_NED":
                self.pos.append((msg.time_boot_ms * 1e-3, msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz))
                if done(self):
                    return

    @property
    def last(self):
        return self.pos[-1]

    def since(self, t0: float):
        return [p for p in self.pos if p[0] >= t0]

    def max_tilt(self, t0: float = 0.0) -> float:
        return max(t for s, t in self.tilt if s >= t0)


def _takeoff(c: Client, track: Track, altitude: float) -> float:
    """Arm and take off to ``altitude`` m (MIS_TAKEOFF_ALT); returns the simulated time of the command."""
    assert _set(c, "MIS_TAKEOFF_ALT", altitude)[0] == pytest.approx(altitude)
    assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    track.until(lambda tr: True)
    t0 = track.last[0]
    assert c.command(m.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN) == m.MAV_RESULT_ACCEPTED
    track.until(lambda tr: -tr.last[3] > altitude - 0.2 and abs(tr.last[6]) < 0.1)
    return t0


def _reposition(c: Client, north: float, east: float, alt: float) -> None:
    lat = round((47.397742 + north / 111194.9) * 1e7)
    lon = round((8.545594 + east / (111194.9 * math.cos(math.radians(47.397742)))) * 1e7)
    c.conn.mav.command_int_send(1, 1, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_DO_REPOSITION, 0, 0,
                                -1, 1, 0, NAN, lat, lon, alt)  # fmt: skip
    assert c.recv(["COMMAND_ACK"], cond=lambda a: a.command == m.MAV_CMD_DO_REPOSITION).result == 0


def test_reposition_190_m_cruises_inside_the_tilt_cone_and_mpc_xy_cruise_changes_in_flight(procs):
    c = _vehicle(procs, 300)
    try:
        tr = Track(c)
        t_cmd = _takeoff(c, tr, 10.0)
        climb = tr.since(t_cmd)
        vz_max = max(-p[6] for p in climb)
        t_climb = climb[-1][0] - t_cmd
        # PX4: MPC_TKO_SPEED 1.5 m/s below MPC_LAND_ALT1 (10 m): 10 m take 6.7 s plus the start (the paper: 0.3 m/s)
        assert vz_max <= TKO_SPEED + 0.15, f"take-off climb {vz_max:.2f} m/s, MPC_TKO_SPEED {TKO_SPEED}"
        assert vz_max >= TKO_SPEED - 0.15 and t_climb < 10.0 / TKO_SPEED + 3.0, (
            f"take-off to 10 m in {t_climb:.1f} s at up to {vz_max:.2f} m/s"
        )
        t0 = tr.last[0]
        _reposition(c, 190.0, 0.0, 10.0)
        tr.until(lambda t: t.last[0] - t0 > 20 and math.hypot(t.last[4], t.last[5]) < 0.05
                 and math.dist(t.last[1:3], (190.0, 0.0)) < 0.5)  # fmt: skip
        leg = tr.since(t0)
        speed = max(math.hypot(p[4], p[5]) for p in leg)
        overshoot = max(p[1] for p in leg) - 190.0
        tilt = tr.max_tilt(t0)
        lateral = max(abs(p[2]) for p in leg)
        figures = f"190 m: max speed {speed:.2f} m/s, tilt {tilt:.1f} deg, overshoot {overshoot:.2f} m, " \
                  f"lateral {lateral:.2f} m, {leg[-1][0] - t0:.1f} s"  # fmt: skip
        print(f"take-off 10 m in {t_climb:.1f} s at up to {vz_max:.2f} m/s; {figures}")
        assert speed <= CRUISE * PEAK, figures
        assert speed >= CRUISE - 0.25, figures  # it does cruise at it
        assert tilt <= TILT_MAX, figures
        assert overshoot < 0.5 and lateral < 0.5, figures
        # MPC_XY_CRUISE set over MAVLink in flight: the way back flies at the new speed
        assert _set(c, "MPC_XY_CRUISE", 8.0)[0] == pytest.approx(8.0)
        t1 = tr.last[0]
        _reposition(c, 0.0, 0.0, 10.0)
        tr.until(lambda t: t.last[0] - t1 > 10 and t.last[1] < 60.0)
        back = max(math.hypot(p[4], p[5]) for p in tr.since(t1))
        print(f"after MPC_XY_CRUISE 8: max speed {back:.2f} m/s")
        assert 7.5 <= back <= 8.0 * PEAK, f"after MPC_XY_CRUISE 8: max speed {back:.2f} m/s ({figures})"
    finally:
        c.close()


# QGC's plan: take-off 50 m, three waypoints 100 m apart, RTL; acceptance radius 0 (the vehicle's NAV_ACC_RAD)
LEGS = ((0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0), (0.0, 0.0))
QGC = [0.0, 0.0, 0.0, NAN]


def _cross_track(n: float, e: float) -> float:
    """Distance to the nearest leg of the plan's path (home → WP1 → WP2 → WP3 → home), m."""
    best = math.inf
    for (an, ae), (bn, be) in itertools.pairwise(LEGS):
        dn, de = bn - an, be - ae
        s = max(0.0, min(1.0, ((n - an) * dn + (e - ae) * de) / (dn * dn + de * de)))
        best = min(best, math.hypot(n - an - s * dn, e - ae - s * de))
    return best


def _descent_time(top: float) -> float:
    """PX4's descent from ``top`` over home: MPC_Z_V_AUTO_DN to RTL_DESCEND_ALT, then the landing profile."""
    dh, t, h = 0.01, 0.0, top
    while h > 0.0:
        t += dh / (ENV.z_v_auto_dn if h > ENV.rtl_descend_alt else landing_speed(h, ENV, 0.7))
        h -= dh
    return t


def test_qgc_mission_keeps_to_the_line_and_lands_on_px4s_profile(procs):
    c = _vehicle(procs, 500)
    try:
        items = [_wp(0, 0.0, 0.0, 50.0, cmd=m.MAV_CMD_NAV_TAKEOFF, p=QGC)]
        items += [_wp(i + 1, n, e, 50.0, p=QGC) for i, (n, e) in enumerate(LEGS[1:4])]
        items.append(_wp(4, 0.0, 0.0, 0.0, cmd=m.MAV_CMD_NAV_RETURN_TO_LAUNCH, p=QGC))
        assert upload(c, items)[0] == m.MAV_MISSION_ACCEPTED
        assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
        assert c.command(m.MAV_CMD_MISSION_START, 0, 0) == m.MAV_RESULT_ACCEPTED
        tr = Track(c)
        tr.until(lambda t: -t.last[3] > 49.0)
        t_top = tr.last[0]
        # fly the three legs and home: until the descent over home starts
        tr.until(lambda t: t.last[0] - t_top > 30 and math.hypot(t.last[1], t.last[2]) < 1.0 and t.last[6] > 0.3,
                 timeout=400)  # fmt: skip
        t_down = tr.last[0]
        legs = [p for p in tr.since(t_top) if p[0] <= t_down]
        xte = max(_cross_track(p[1], p[2]) for p in legs)
        tilt = tr.max_tilt(t_top)
        speed = max(math.hypot(p[4], p[5]) for p in legs)
        # the descent: until the vehicle is on the ground (and disarms, COM_DISARM_LAND)
        tr.until(lambda t: -t.last[3] < 0.1 and abs(t.last[6]) < 0.05, timeout=300)
        t_ground = tr.last[0]
        descent = t_ground - t_down
        expected = _descent_time(50.0)
        figures = (f"legs: cross-track max {xte:.2f} m, tilt max {tilt:.1f} deg, speed max {speed:.2f} m/s; "
                   f"descent 50 m in {descent:.1f} s (PX4's profile {expected:.1f} s, MPC_LAND_SPEED alone "
                   f"{50 / 0.7:.0f} s)")  # fmt: skip
        print(figures)
        assert xte < 2.5, figures  # NAV_ACC_RAD (2 m) cuts the corners; the legs themselves stay on the line
        assert tilt <= TILT_MAX, figures
        assert speed <= CRUISE * PEAK, figures
        assert expected - 2.0 <= descent <= expected + 8.0, figures
        c.recv(["HEARTBEAT"], timeout=60, cond=lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
    finally:
        c.close()


def test_preflight_auto_disarm_after_com_disarm_prflt(procs):
    c = _vehicle(procs, 120)
    try:
        assert _set(c, "COM_DISARM_PRFLT", 2.0)[0] == pytest.approx(2.0)
        tr = Track(c)
        assert c.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
        tr.until(lambda t: True)
        t_arm = tr.last[0]  # the first sample after the ACK: within one sample period of the arming
        c.wait_text("COM_DISARM_PRFLT")
        tr.until(lambda t: True)
        after = tr.last[0] - t_arm
        # the texts go out between two control steps; position samples come every ~0.2 s simulated (--speed 6)
        print(f"disarmed {after:.2f} s after arming (COM_DISARM_PRFLT 2 s)")
        assert 1.7 <= after <= 3.0, f"disarmed {after:.2f} s after arming (COM_DISARM_PRFLT 2 s)"
        c.recv(["HEARTBEAT"], timeout=30, cond=lambda h: not h.base_mode & m.MAV_MODE_FLAG_SAFETY_ARMED)
        # a value out of PX4's range is refused and the old one stays
        c.conn.mav.param_set_send(1, 1, b"COM_DISARM_PRFLT", 50.0, m.MAV_PARAM_TYPE_REAL32)
        v = c.recv(["PARAM_VALUE"], cond=lambda p: p.param_id == "COM_DISARM_PRFLT")
        assert v.param_value == pytest.approx(2.0)
    finally:
        c.close()
