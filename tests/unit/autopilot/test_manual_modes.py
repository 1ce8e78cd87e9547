"""Position (POSCTL) and altitude (ALTCTL) modes flown in-process on the real plant with stick inputs: switching
rules, throttle take-off, the stick law's speeds, braking and holding, tilt, and the manual-control loss
failsafe on simulated time."""

import math
from dataclasses import replace

import pytest

from autopilot.commander import SEVERITY_CRITICAL
from autopilot.common.modes import LandedState, Mode
from autopilot.common.rotations import euler_zyx_from_quat, wrap_pi
from autopilot.control.sticks import Sticks
from tests.support.stick_flight import CENTRE, StickFlight


def curve(x, e=0.6, dz=0.1):
    """PX4's expo(deadzone(x)), written out."""
    y = 0.0 if abs(x) <= dz else math.copysign((abs(x) - dz) / (1.0 - dz), x)
    return (1.0 - e) * y + e * y**3


class Flight(StickFlight):
    def airborne_in_posctl(self, height=3.0):
        assert self.fc.set_mode(Mode.POSCTL)[0]
        assert self.fc.arm()[0]
        t = 0.0
        while -self.pos[2] < height and t < 20.0:
            self.fly(0.1, Sticks(0.0, 0.0, 0.8, 0.0))
            t += 0.1
        self.fly(4.0)  # centred: brake the climb and lock the altitude


def test_switch_needs_manual_control_input_and_com_rc_in_mode():
    f = Flight()
    ok, why = f.fc.set_mode(Mode.POSCTL)
    assert not ok and why == "POSCTL refused: No manual control input"
    assert f.fc.set_mode(Mode.ALTCTL) == (False, "ALTCTL refused: No manual control input")
    f.fc.config = replace(
        f.fc.config, commander=replace(f.fc.config.commander, rc_in_mode=0)
    )  # RC only: MAVLink sticks do not count
    assert not f.fc.set_manual_control(CENTRE)
    assert not f.fc.set_mode(Mode.POSCTL)[0]
    f.fc.config = replace(f.fc.config, commander=replace(f.fc.config.commander, rc_in_mode=1))
    assert f.fc.set_manual_control(CENTRE)
    assert f.fc.set_mode(Mode.POSCTL) == (True, "mode POSCTL")
    assert f.fc.mode is Mode.POSCTL


def test_armed_in_posctl_it_idles_until_the_throttle_passes_65_percent_then_climbs_at_the_stick_rate():
    f = Flight()
    f.fly(0.1)
    assert f.fc.set_mode(Mode.POSCTL)[0] and f.fc.arm()[0]
    f.fly(3.0, Sticks(0.0, 0.0, 0.25, 0.0))  # above centre but below the take-off threshold
    assert -f.pos[2] < 0.02 and f.fc.landed is LandedState.ON_GROUND
    f.fly(4.0, Sticks(0.0, 0.0, 0.8, 0.0))
    want = 3.0 * curve(0.8)  # MPC_Z_VEL_MAX_UP × the curve: 1.78 m/s
    assert -f.vel[2] == pytest.approx(want, abs=0.05)
    assert f.fc.landed is LandedState.IN_AIR
    released = f.pos[2]
    f.fly(12.0)
    z = f.pos[2]
    assert abs(z - released) < 2.0  # braked (velocity loop, K4 = 1/s), locked below MPC_HOLD_MAX_Z, settled
    f.fly(5.0)
    assert abs(f.pos[2] - z) < 0.05  # centred throttle: altitude held
    f.fly(4.5, Sticks(0.0, 0.0, -1.0, 0.0))
    assert f.vel[2] == pytest.approx(1.5, abs=0.05)  # MPC_Z_VEL_MAX_DN at zero throttle
    f.fly(6.0, Sticks(0.0, 0.0, -1.0, 0.0))  # down to the ground: landed, then COM_DISARM_LAND disarms
    assert "landed" in f.events and not f.fc.armed


def test_position_mode_flies_the_stick_speed_along_the_heading_then_brakes_and_holds():
    f = Flight()
    f.fly(0.1)
    f.airborne_in_posctl()
    heading = f.yaw
    f.fly(10.0, Sticks(0.6, 0.0, 0.0, 0.0))  # MPC_POS_MODE 4: the velocity setpoint's time constant is 1.7 s
    want = 10.0 * curve(0.6)  # MPC_VEL_MANUAL × the curve: 3.25 m/s
    speed = math.hypot(f.vel[0], f.vel[1])
    assert speed == pytest.approx(want, abs=0.05)
    assert abs(wrap_pi(math.atan2(f.vel[1], f.vel[0]) - heading)) < math.radians(2.0)
    centred_at = f.pos
    f.fly(8.0)
    stop = f.pos
    assert math.hypot(f.vel[0], f.vel[1]) < 0.05
    assert math.dist(centred_at[:2], stop[:2]) < 5.0  # braked within 5 m from 3.25 m/s
    f.fly(5.0)
    assert math.dist(stop, f.pos) < 0.1  # and holds


def test_direct_velocity_position_mode_mpc_pos_mode_0():
    f = Flight()
    f.fly(0.1)
    p = f.fc.config.commander
    f.fc.config = replace(f.fc.config, commander=replace(p, sticks=replace(p.sticks, pos_mode=0)))
    f.airborne_in_posctl()
    f.fly(6.0, Sticks(0.0, 0.6, 0.0, 0.0))  # roll right: the velocity loop's own time constant only (1 s)
    assert math.hypot(f.vel[0], f.vel[1]) == pytest.approx(10.0 * curve(0.6), abs=0.05)
    centred_at = f.pos
    f.fly(8.0)
    stop = f.pos
    assert math.dist(centred_at[:2], stop[:2]) < 5.0
    f.fly(5.0)
    assert math.dist(stop, f.pos) < 0.1


def test_yaw_stick_turns_at_the_stick_rate_and_the_heading_holds_where_it_stops():
    f = Flight()
    f.fly(0.1)
    f.airborne_in_posctl()
    rates = []
    f.fly(1.0, Sticks(0.0, 0.0, 0.0, 0.5))
    f.fly(2.0, Sticks(0.0, 0.0, 0.0, 0.5), watch=lambda s: rates.append(s.rates[2]))
    want = math.radians(150.0) * curve(0.5)  # MPC_MAN_Y_MAX × the curve: 34.6 deg/s
    assert sum(rates) / len(rates) == pytest.approx(want, rel=0.05)
    f.fly(2.0)
    held = f.yaw
    f.fly(3.0)
    assert abs(wrap_pi(f.yaw - held)) < math.radians(1.0)


def test_full_yaw_stick_turns_at_the_attitude_reference_limit():
    # PX4 would turn at MPC_MAN_Y_MAX (150 deg/s); the reference model caps yaw at 2 rad/s (px4-compatibility §10.4)
    f = Flight()
    f.fly(0.1)
    f.airborne_in_posctl()
    rates = []
    f.fly(2.0, Sticks(0.0, 0.0, 0.0, 1.0))
    f.fly(2.0, Sticks(0.0, 0.0, 0.0, 1.0), watch=lambda s: rates.append(s.rates[2]))
    assert sum(rates) / len(rates) == pytest.approx(f.fc.config.reference.rate_max[2], rel=0.03)


def test_altitude_mode_tilts_with_the_stick_holds_altitude_but_not_position():
    f = Flight()
    f.fly(0.1)
    f.airborne_in_posctl()
    assert f.fc.set_mode(Mode.ALTCTL)[0]
    z = f.pos[2]
    tilts = []

    def tilt(s):
        roll, pitch, _ = euler_zyx_from_quat(s.q)
        tilts.append(math.degrees(math.acos(math.cos(roll) * math.cos(pitch))))

    f.fly(1.5, Sticks(0.5, 0.0, 0.0, 0.0))
    f.fly(0.5, Sticks(0.5, 0.0, 0.0, 0.0), watch=tilt)
    want = math.degrees(math.atan(0.5 * math.tan(math.radians(35.0))))  # MPC_MAN_TILT_MAX, raw stick: 19.3 deg
    assert sum(tilts) / len(tilts) == pytest.approx(want, abs=1.0)
    f.fly(3.0)
    v = math.hypot(f.vel[0], f.vel[1])
    assert v > 3.0  # centred sticks level the vehicle, nothing brakes it (no position hold in ALTCTL)
    f.fly(2.0)
    assert math.hypot(f.vel[0], f.vel[1]) == pytest.approx(v, rel=0.05)
    assert abs(f.pos[2] - z) < 0.3


def test_loss_of_manual_control_returns_after_com_rc_loss_t_and_regain_is_reported():
    f = Flight()
    f.fly(0.1)
    f.airborne_in_posctl()
    f.fly(0.45, None)  # COM_RC_LOSS_T = 0.5 s
    assert f.fc.mode is Mode.POSCTL and not f.alerts
    f.fly(0.1, None)
    assert (SEVERITY_CRITICAL, "Manual control lost") in f.alerts
    assert (SEVERITY_CRITICAL, "Failsafe activated: manual control lost, returning") in f.alerts
    assert f.fc.mode is Mode.RTL
    f.fly(1.0, None)
    f.fly(0.1)
    assert any(e.startswith("Manual control regained after 1.") for e in f.events), f.events
    assert f.fc.mode is Mode.RTL  # as PX4: the regain does not switch back


def test_loss_action_parameter_and_ground_fallback():
    f = Flight()
    f.fly(0.1)
    f.fc.config = replace(f.fc.config, commander=replace(f.fc.config.commander, rc_loss_action=3, rc_loss_timeout=2.0))
    f.airborne_in_posctl()
    f.fly(1.9, None)
    assert f.fc.mode is Mode.POSCTL
    f.fly(0.2, None)
    assert f.fc.mode is Mode.LAND
    # on the ground, armed in POSCTL: the loss idles in HOLD rather than fly a failsafe
    g = Flight()
    g.fly(0.1)
    assert g.fc.set_mode(Mode.POSCTL)[0] and g.fc.arm()[0]
    g.fly(1.0, None)
    assert g.fc.mode is Mode.HOLD and g.fc.armed and -g.pos[2] < 0.02


def test_armed_without_sticks_their_loss_is_no_failsafe_until_they_come_back():
    f = Flight()
    f.fly(0.1)
    f.fly(0.2)  # sticks seen once ...
    f.fly(1.0, None)  # ... and lost on the ground
    assert (SEVERITY_CRITICAL, "Manual control lost") in f.alerts
    assert f.fc.arm()[0] and f.fc.set_mode(Mode.TAKEOFF)[0]
    f.fly(8.0, None)
    assert f.fc.mode is Mode.HOLD and "takeoff complete" in f.events  # no failsafe: armed while lost
    f.fly(0.5)  # the sticks are back: from now on their loss counts (PX4 failsafe.cpp)
    assert any(e.startswith("Manual control regained") for e in f.events)
    f.fly(0.6, None)
    assert f.fc.mode is Mode.RTL
    assert (SEVERITY_CRITICAL, "Failsafe activated: manual control lost, returning") in f.alerts


def test_gps_lost_in_position_mode_falls_back_to_altitude_mode():
    from autopilot.common.failures import parse

    f = Flight()
    f.fly(0.1)
    f.airborne_in_posctl()
    f.sim.inject(parse("gps", "off"))
    f.fly(5.0)  # EKF2_NOAID_TOUT (5 s) after the GPS is judged failed
    assert f.fc.mode is Mode.POSCTL
    f.fly(1.0)
    assert f.fc.mode is Mode.ALTCTL and f.fc.armed
    assert (SEVERITY_CRITICAL, "Failsafe activated: no global position, altitude mode") in f.alerts


def test_sticks_first_seen_in_flight_count_for_the_loss_and_nan_never_flies():
    f = Flight()
    f.fly(0.1, None)
    assert f.fc.arm()[0] and f.fc.set_mode(Mode.TAKEOFF)[0]  # armed before any stick input
    f.fly(8.0, None)
    assert not f.fc.set_manual_control(Sticks(math.nan, 0.0, 0.0, 0.0))  # refused, not stored
    assert not f.fc.set_mode(Mode.POSCTL)[0]
    f.fly(0.5)  # the joystick connects in flight ...
    assert f.fc.set_mode(Mode.POSCTL)[0]
    f.fly(0.6, None)  # ... and goes quiet: that loss counts
    assert f.fc.mode is Mode.RTL
