"""Every row of the failure → failsafe table (docs/px4-compatibility.md §9), flown in lockstep in-process on the real
plant: the final mode, armed state, status texts, health bit, and the PX4 parameter that selects the reaction.

The failures go in exactly as a ground station's MAV_CMD_INJECT_FAILURE does (the simulator's units through
Simulation.inject, the flight controller's through FlightController.inject_failure) or from a scenario's schedule.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from autopilot.battery import BatteryParams
from autopilot.common.failures import Failure, Kind, Scheduled, Unit, parse
from autopilot.common.mavlink_dialect import common as m
from autopilot.common.modes import Mode
from autopilot.common.rotations import euler_zyx_from_quat, wrap_pi
from autopilot.common.simlink.messages import decode, encode
from autopilot.config import apply_profile
from autopilot.failsafe import LOW_BAT_LAND, LOW_BAT_RETURN_THEN_LAND, LOW_BAT_WARN
from autopilot.flight_controller import FlightController
from autopilot.health import BITS
from sim import runner, scenario
from sim.runner import through_codec
from sim.simulation import Simulation
from tests.support.harness import Harness

HOVER = ((0.0, 0.0, 3.0, 0.0),)
BOX = ((0.0, 0.0, 2.0, 0.0), (4.0, 0.0, 2.0, 0.0), (4.0, 4.0, 2.0, 0.0), (0.0, 4.0, 2.0, 0.0))


class Flight:
    """One vehicle, plant and flight controller in lockstep; the news collected as a ground station gets it."""

    def __init__(
        self, waypoints=HOVER, duration=60.0, feedback="truth", faults=(), profile="paper", **failsafe
    ) -> None:
        sc = replace(scenario.paper(), waypoints=waypoints, duration=duration, feedback=feedback, faults=faults)
        cfg = apply_profile(runner.flight_controller_config(sc), {"feedback": feedback}, profile)
        cfg = replace(cfg, failsafe=replace(cfg.failsafe, **failsafe))
        self.sc, self.sim = sc, Simulation(sc)
        self.fc = FlightController(cfg, runner.mission(sc), auto_start=True)
        self.texts: list[tuple[float, str]] = []
        self.modes: list[tuple[float, Mode]] = []
        self.track: list[tuple[float, float, float]] = []  # t, estimated altitude error, heading error (deg)
        self.tilt: list[tuple[float, float]] = []  # t, the true tilt from level (deg)

    @property
    def t(self) -> float:
        return self.sim.k * self.sc.control_period

    def run(self, until: float, inject: tuple[float, Failure] | None = None) -> Flight:
        while self.t < until and not self.sim.done:
            if inject is not None and self.t >= inject[0]:
                f = inject[1]
                if f.unit in (Unit.BATTERY,):
                    assert self.fc.inject_failure(f)[0]
                else:
                    self.sim.inject(f)
                inject = None
            act, state = self.fc.step(*through_codec(self.sim.sensor_messages()))
            self.sim.apply(decode(encode(act)), decode(encode(state)))
            news = self.fc.take_news()
            self.texts += [(self.t, e) for e in news.events] + [(self.t, text) for _, text in news.alerts]
            if not self.modes or self.modes[-1][1] is not self.fc.mode:
                self.modes.append((self.t, self.fc.mode))
            st = self.fc.state
            if st is not None:
                truth = self.sim.state
                dz = st.position[2] - truth.position[2]
                dyaw = math.degrees(wrap_pi(euler_zyx_from_quat(st.q)[2] - euler_zyx_from_quat(truth.q)[2]))
                self.track.append((self.t, dz, dyaw))
                roll, pitch, _ = euler_zyx_from_quat(truth.q)
                self.tilt.append((self.t, math.degrees(math.acos(math.cos(roll) * math.cos(pitch)))))
        return self

    def said(self, fragment: str) -> float | None:
        """When a status text containing ``fragment`` came, or None."""
        return next((t for t, text in self.texts if fragment in text), None)

    def healthy(self, unit: Unit) -> bool:
        return bool(self.fc.health.bits & BITS[unit])

    @property
    def altitude(self) -> float:
        return -self.sim.state.position[2]


def test_gps_lost_in_a_mission_descends_after_the_dead_reckoning_time_and_disarms_on_the_ground():
    f = Flight(BOX, duration=60.0).run(6.0, (4.0, parse("gps", "off")))
    assert not f.healthy(Unit.GPS) and f.said("GPS #0 fail: TIMEOUT") == pytest.approx(4.5, abs=0.1)
    assert f.fc.mode is Mode.MISSION  # EKF2_NOAID_TOUT = 5 s of dead reckoning first
    f.run(60.0)
    t_land = f.said("Failsafe activated: no global position")
    assert t_land == pytest.approx(4.5 + 5.0, abs=0.1)
    assert (Mode.LAND in [mode for _, mode in f.modes]) and not f.fc.armed and f.altitude < 0.05
    assert f.said("disarmed after landing") > t_land


def _px4_hover(altitude: float) -> Harness:
    h = Harness(duration=300.0, configure=lambda c: apply_profile(c, {}, "px4"))
    h.run_until(lambda: h.fc.arm()[0], 30.0)  # once the estimator has a state
    h.fc.set_takeoff_altitude(altitude)
    assert h.fc.set_mode(Mode.TAKEOFF)[0]
    h.run_until(lambda: h.fc.mode is not Mode.TAKEOFF, 60.0)
    return h


def test_gps_lost_with_the_px4_profile_descends_level_and_disarms_as_px4_descend():
    """PX4's estimator and envelope, the GPS lost just after a take-off: once the dead-reckoning time is over,
    nothing steers by the drifting horizontal estimate (PX4's Descend) and the land detector ignores its velocity,
    so the vehicle comes down level, stays down and disarms. Steering by the estimate would chase it across
    the ground, climb again and stay armed for minutes."""
    h = _px4_hover(2.5)
    h.sim.inject(Failure(Unit.GPS, Kind.OFF))
    h.run_until(lambda: any("no global position, descending" in text for _, text in h.alerts), 10.0)
    tilt, height = [], []
    while h.fc.armed and h.fc.time < 150.0:
        h.step(0.1)
        roll, pitch, _ = euler_zyx_from_quat(h.sim.state.q)
        tilt.append(math.degrees(math.acos(math.cos(roll) * math.cos(pitch))))
        height.append(h.altitude)
    assert not h.fc.armed and "disarmed after landing" in h.events and len(height) < 150  # within 15 s
    assert max(tilt[10:]) < 3.0  # level, once the loop has let go of the horizontal position
    touchdown = next(i for i, z in enumerate(height) if z < 0.05)
    assert max(height[touchdown:]) < 0.05  # down, and it stays down


def test_without_a_position_the_modes_that_steer_by_it_are_refused():
    h = _px4_hover(5.0)
    h.sim.inject(Failure(Unit.GPS, Kind.OFF))
    h.run_until(lambda: not h.com.position_valid, 10.0)
    for mode in (Mode.HOLD, Mode.MISSION, Mode.RTL, Mode.ORBIT):
        ok, why = h.fc.set_mode(mode)
        assert not ok and why == f"{mode.name} refused: no global position"
    assert h.fc.mode is Mode.LAND


def test_a_gps_back_during_the_descent_lands_where_the_vehicle_is_then():
    """PX4 leaves Descend for Land once the position is back, and Land starts at the vehicle's position: it does not
    fly back to where the landing began before the position was lost."""
    h = _px4_hover(20.0)
    h.sim.inject(Failure(Unit.GPS, Kind.OFF))
    h.run_until(lambda: not h.com.position_valid, 10.0)
    h.run_until(lambda: h.altitude < 12.0, 60.0)
    h.sim.inject(Failure(Unit.GPS, Kind.OK))
    h.run_until(lambda: h.com.position_valid, 10.0)
    back = h.fc.state.position
    assert math.hypot(back[0], back[1]) > 2.0  # it drifted from where the landing began (the take-off point)
    h.run_until(lambda: not h.fc.armed, 90.0)
    landed = h.fc.state.position
    assert math.hypot(landed[0] - back[0], landed[1] - back[1]) < 0.3


def test_gps_loss_delay_is_the_parameter():
    f = Flight(BOX, duration=20.0, position_loss_delay=1.0).run(20.0, (4.0, parse("gps", "off")))
    assert f.said("Failsafe activated: no global position") == pytest.approx(4.5 + 1.0, abs=0.1)


def test_gps_lost_with_estimated_feedback_too():
    f = Flight(BOX, duration=40.0, feedback="estimated").run(40.0, (8.0, parse("gps", "off")))
    assert f.said("GPS #0 fail") and f.said("Failsafe activated: no global position")
    assert not f.fc.armed and f.altitude < 0.05


def test_gps_wrong_reports_a_2d_fix_and_fails_the_gps_health():
    f = Flight(HOVER, duration=12.0).run(12.0, (4.0, parse("gps", "wrong")))
    assert f.said("GPS #0 fail: NO FIX") and not f.healthy(Unit.GPS)


def test_baro_stuck_with_estimated_feedback_is_rejected_by_the_innovation_gate_and_the_altitude_holds():
    # stuck on the ground, then the climb: the frozen reading disagrees more and more with the estimate
    f = Flight(((0.0, 0.0, 4.0, 0.0),), duration=20.0, feedback="estimated")
    f.run(20.0, (0.5, parse("baro", "stuck")))
    assert not f.healthy(Unit.BARO) and f.said("Baro #0 fail")
    assert Unit.BARO in f.fc.estimator.rejecting or Unit.BARO in f.fc.estimator.ignore
    dz = np.array([row[1] for row in f.track if row[0] > 8.0])
    assert np.abs(dz).max() < 0.3  # the estimate follows GPS, not the stuck barometer
    assert f.altitude == pytest.approx(4.0, abs=0.3) and f.fc.armed  # PX4: no failsafe for a bad barometer


def test_mag_garbage_with_estimated_feedback_is_rejected_and_the_heading_holds():
    f = Flight(((0.0, 0.0, 2.0, 0.5),), duration=20.0, feedback="estimated")
    f.run(20.0, (10.0, parse("mag", "garbage")))
    assert not f.healthy(Unit.MAG) and f.said("Compass #0 fail")
    yaw = np.array([abs(row[2]) for row in f.track if row[0] > 10.0])
    assert yaw.max() < 2.0 and f.fc.armed


@pytest.mark.parametrize("unit", ["gyro", "accel"])
def test_imu_lost_in_flight_terminates(unit):
    f = Flight(HOVER, duration=10.0).run(10.0, (6.0, parse(unit, "off")))
    name = "Gyro" if unit == "gyro" else "Accel"
    assert f.said(f"{name} #0 fail: TIMEOUT") and f.said("flight termination")
    assert not f.fc.armed and f.altitude < 0.05  # motors off: it fell
    assert not f.healthy(Unit.GYRO if unit == "gyro" else Unit.ACCEL)


def _hover_through_imu_wrong(unit: str, bias: float, kind: Kind = Kind.WRONG) -> tuple[Flight, float]:
    """A 4 m estimated hover, the failure (``bias``: its magnitude, 0 the default) in force from 14 s to 34 s: the
    flight, and the largest true altitude deviation from the hover before it (sampled every 0.1 s)."""
    f = Flight(((0.0, 0.0, 4.0, 0.0),), duration=40.0, feedback="estimated").run(12.0)
    hover = f.altitude
    f.run(14.5, (14.0, Failure.from_numbers(Unit.GYRO if unit == "gyro" else Unit.ACCEL, kind, 1, bias)))
    assert f.sim.failures.sensors, "the failure is in force"
    worst = 0.0
    while f.t < 34.0:
        f.run(f.t + 0.1)
        worst = max(worst, abs(f.altitude - hover))
    return f, worst


@pytest.mark.parametrize("unit", ["gyro", "accel"])
def test_imu_wrong_is_a_bias_the_estimated_hover_holds_its_altitude_through(unit):
    # PX4's suite: altitude within 1 m of the hover for 20 s of the default bias (param4 0), health untouched
    f, worst = _hover_through_imu_wrong(unit, 0.0)
    assert worst < 1.0, worst
    assert f.fc.armed and f.healthy(Unit.GYRO if unit == "gyro" else Unit.ACCEL)


@pytest.mark.parametrize("kind", [Kind.GARBAGE, Kind.DRIFT])
@pytest.mark.parametrize("unit", ["gyro", "accel"])
def test_imu_noise_and_drift_of_the_default_size_are_flown_through_within_1_m(unit, kind):
    # PX4's suite injects garbage and drift with its default SYS_FAIL_{G,A}_* and expects the same 1 m band
    f, worst = _hover_through_imu_wrong(unit, 0.0, kind)
    assert worst < 1.0, worst
    assert f.fc.armed


def test_imu_wrong_reaches_the_flight():
    # a bias far beyond what the estimator learns moves the vehicle off its altitude: the injection is flown
    _, worst = _hover_through_imu_wrong("accel", 15.0)
    assert worst > 1.0, worst


def test_motor_off_is_detected_as_an_attitude_failure_and_the_vehicle_comes_down_and_disarms():
    f = Flight(HOVER, duration=20.0).run(20.0, (6.0, parse("motor", "off", 1)))
    assert f.said("Preflight Fail: Attitude failure") < 7.0
    assert not f.fc.armed and f.altitude < 0.05 and f.said("disarmed after landing")


def test_motor_off_with_flight_termination_enabled_stops_the_motors_at_once():
    f = Flight(HOVER, duration=12.0, flight_termination=True).run(12.0, (6.0, parse("motor", "off", 1)))
    t = f.said("Attitude failure")
    assert t is not None and f.said("flight termination") == t and not f.fc.armed


def test_a_scheduled_motor_failure_takes_effect_at_its_step():
    f = Flight(HOVER, duration=10.0, faults=(Scheduled(6.0, parse("motor", "off", 2)),)).run(10.0)
    (applied,) = f.sim.failures.history
    assert applied.t == pytest.approx(6.0) and applied.source == "scenario" and f.sim.failures.motors[1] == 0.0
    assert f.said("Attitude failure")


@pytest.mark.parametrize(
    "action, modes",
    [(LOW_BAT_WARN, [Mode.MISSION]), (LOW_BAT_LAND, [Mode.LAND]), (LOW_BAT_RETURN_THEN_LAND, [Mode.RTL, Mode.LAND])],
)
def test_battery_low_critical_emergency_follow_com_low_bat_act(action, modes):
    f = Flight(((3.0, 3.0, 3.0, 0.0),), duration=75.0, low_battery_action=action)
    f.fc.battery.p = BatteryParams(capacity_mah=200.0, sim_enable=False)  # a small pack drained by thrust: low,
    # critical and emergency within a minute
    f.run(75.0)
    assert f.said("Low battery") < f.said("Critical battery") <= f.said("Emergency battery level")
    t_crit = f.said("Critical battery")
    after = [next(mode for t, mode in reversed(f.modes) if t <= t_crit)] + [mode for t, mode in f.modes if t > t_crit]
    assert [mm for mm in after if mm is not Mode.HOLD][: len(modes)] == modes, after
    if action == LOW_BAT_WARN:
        assert f.fc.armed and f.altitude > 2.5  # PX4's reference default only warns
    else:
        assert f.said("Failsafe activated") and not f.fc.armed and f.altitude < 0.05


def test_battery_wrong_reports_just_below_critical_and_returns():
    f = Flight(((3.0, 3.0, 3.0, 0.0),), duration=60.0).run(60.0, (8.0, parse("battery", "wrong")))
    assert f.fc.battery.remaining == pytest.approx(0.06)
    assert f.said("Critical battery") and f.said("returning")
    assert Mode.RTL in [mode for _, mode in f.modes] and not f.fc.armed
    assert math.hypot(f.sim.state.position[0], f.sim.state.position[1]) < 0.6  # landed at home


def test_failure_injection_disabled_is_refused():
    f = Flight(HOVER, duration=1.0, failure_injection=False)
    f.run(0.5)
    ok, why = f.fc.inject_failure(parse("battery", "wrong"))
    assert not ok and "SYS_FAILURE_EN" in why


def test_health_bits_in_sys_status_follow_the_sensors():
    from autopilot.mavlink.snapshot import telemetry_from

    f = Flight(HOVER, duration=8.0).run(4.0)
    t = telemetry_from(f.fc, None)
    assert t.sensors_health & m.MAV_SYS_STATUS_SENSOR_GPS and t.armable is False  # armed and flying
    f.run(8.0, (4.0, parse("gps", "off")))
    assert not telemetry_from(f.fc, None).sensors_health & m.MAV_SYS_STATUS_SENSOR_GPS
