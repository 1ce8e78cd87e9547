"""State estimator (autopilot.estimation): open-loop accuracy on the paper flight, the kinematic-acceleration
correction, convergence at rest, and robustness to NaN / inf sensor fields."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.common.geo import DEFAULT_HOME
from autopilot.common.rotations import (
    euler_zyx_from_quat,
    quat_conj,
    quat_from_euler_zyx,
    quat_mul,
    rotvec_from_quat,
    wrap_pi,
)
from autopilot.common.simlink.messages import ActuatorControls, HilGps, HilSensor, decode, encode
from autopilot.estimation.estimator import EstimatedState, Estimator, EstimatorParams
from autopilot.flight_controller import FlightController
from sim import runner, scenario
from sim.runner import through_codec
from sim.scenario import InitialState, Scenario
from sim.simulation import Simulation

NAN, INF = math.nan, math.inf
CONVERGED = 3.0  # s allowed for convergence before accuracy is judged


def recorded_flight(sc: Scenario | None = None):
    """The paper flight on truth feedback (sim/runner.py ``fly``'s loop), with every step's decoded messages.

    Returns (scenario, rows), rows[k] = (HilSensor, HilGps | None, Odometry, simulator's gyro bias at step k).
    """
    sc = sc or scenario.paper()
    sim = Simulation(sc)
    fc = FlightController(runner.flight_controller_config(sc), runner.mission(sc), auto_start=True)
    rows = []
    while not sim.done:
        sensor, gps, truth = through_codec(sim.sensor_messages())
        assert truth is not None
        rows.append((sensor, gps, truth, sim.sensors.gyro_bias))
        act, state = fc.step(sensor, gps, truth)
        sim.apply(decode(encode(act)), decode(encode(state)))  # type: ignore[arg-type]
    return sc, tuple(rows)


def attitude_error_deg(q_est, q_true) -> float:
    r = rotvec_from_quat(quat_mul(quat_conj(q_true), q_est))
    return math.degrees(math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2))


def run_estimator(params: EstimatorParams, sc: Scenario, rows, corrupt=None):
    """Errors per step: attitude (deg), position (m), velocity (m/s), worst gyro-bias component (rad/s)."""
    est = Estimator(params, sc.home, sc.control_period)
    att, pos, vel, bias, states = [], [], [], [], []
    for k, (sensor, gps, truth, b_true) in enumerate(rows):
        if corrupt is not None:
            sensor, gps = corrupt(k, sensor, gps)
        e = est.update(sensor, gps)
        states.append(e)
        att.append(attitude_error_deg(e.q, truth.q))
        pos.append(math.dist(e.position, truth.position))
        vel.append(math.dist(e.velocity, truth.velocity))
        bias.append(max(abs(x - y) for x, y in zip(e.gyro_bias, b_true)))
    return np.array(att), np.array(pos), np.array(vel), np.array(bias), states


def all_finite(s: EstimatedState) -> bool:
    return all(math.isfinite(x) for x in (*s.position, *s.velocity, *s.q, *s.rates, *s.gyro_bias))


@pytest.fixture(scope="module")
def flight():
    return recorded_flight()


def test_open_loop_accuracy_on_the_paper_flight(flight):
    sc, rows = flight
    att, pos, vel, bias, states = run_estimator(EstimatorParams(), sc, rows)
    assert all(s.valid for s in states)  # GPS and IMU both arrive at t = 0
    m = slice(round(CONVERGED / sc.control_period), None)
    rms = math.sqrt(float(np.mean(att[m] ** 2)))
    print(
        f"attitude rms {rms:.3f}° max {att[m].max():.3f}°, position max {pos[m].max():.4f} m, "
        f"velocity max {vel[m].max():.4f} m/s, bias error at end {bias[-1]:.5f} rad/s"
    )
    assert rms < 0.5
    assert att[m].max() < 1.5
    assert pos[m].max() < 0.1
    assert vel[m].max() < 0.2
    assert bias[-1] < 0.005


def test_kinematic_acceleration_correction_matters(flight):
    """The plant has no drag: in a manoeuvre the accelerometer is not gravity, and a filter that takes it as
    gravity tilts with every acceleration. The GPS-derived acceleration removes that."""
    sc, rows = flight
    v = np.array([r[2].velocity for r in rows])
    acc = np.gradient(v, sc.control_period, axis=0)
    t = np.arange(len(rows)) * sc.control_period
    manoeuvre = (t > CONVERGED) & (np.hypot(acc[:, 0], acc[:, 1]) > 0.2)
    assert manoeuvre.sum() > 200  # the paper flight accelerates for several seconds
    with_gps = run_estimator(EstimatorParams(), sc, rows)[0]
    without = run_estimator(EstimatorParams(use_gps_acceleration=False), sc, rows)[0]
    rms_with = math.sqrt(float(np.mean(with_gps[manoeuvre] ** 2)))
    rms_without = math.sqrt(float(np.mean(without[manoeuvre] ** 2)))
    print(f"attitude rms during accelerations: {rms_with:.3f}° with, {rms_without:.3f}° without the correction")
    assert rms_without > 2.0 * rms_with
    assert rms_without > 0.5  # and the uncorrected filter is clearly wrong, not just worse


def static_rows(duration: float = 10.0, heading: float = 1.0):
    """Sensor messages of a vehicle resting on the ground, motors off."""
    sc = Scenario(name="static", duration=duration, waypoints=(), initial=InitialState(heading=heading))
    sim = Simulation(sc)
    rows = []
    while not sim.done:
        sensor, gps, truth = through_codec(sim.sensor_messages())
        rows.append((sensor, gps, truth, sim.sensors.gyro_bias))
        sim.apply(ActuatorControls(sim.time_usec, (0.0, 0.0, 0.0, 0.0), False))
    return sc, rows


@pytest.mark.parametrize("perturb", [False, True], ids=["triad-start", "perturbed-start"])
def test_static_vehicle_converges_to_level_and_true_yaw(perturb):
    sc, rows = static_rows()
    est = Estimator(EstimatorParams(), sc.home, sc.control_period)
    tail = []
    for k, (sensor, gps, truth, _) in enumerate(rows):
        e = est.update(sensor, gps)
        if k == 0 and perturb:
            # Start 4° / −3° tilted and 20° off in heading instead of at the TRIAD solution.
            est.q = quat_mul(quat_from_euler_zyx(math.radians(4.0), math.radians(-3.0), math.radians(20.0)), est.q)
        if k * sc.control_period >= 8.0:
            roll, pitch, yaw = euler_zyx_from_quat(e.q)
            yaw_true = euler_zyx_from_quat(truth.q)[2]
            tail.append((math.hypot(roll, pitch), abs(wrap_pi(yaw - yaw_true))))
    tilt, yaw_err = np.degrees(np.array(tail)).T
    print(f"last 2 s: tilt max {tilt.max():.3f}°, yaw error max {yaw_err.max():.3f}°")
    assert tilt.max() < 0.5
    assert yaw_err.max() < 1.0
    # The setup: resting at its initial heading (the plant lets disturbance torques creep it by hundredths of °).
    assert abs(math.degrees(euler_zyx_from_quat(rows[-1][2].q)[2]) - math.degrees(math.pi / 2 - 1.0)) < 0.1


def _nan_schedule(k: int, sensor: HilSensor, gps: HilGps | None):
    """Corrupt a field or group every few steps, with NaN or ±inf, in all sensor groups."""
    bad = (NAN, INF, -INF)[k % 3]
    kind = (k // 7) % 8
    if k % 7:
        return sensor, gps
    if kind == 0:
        sensor = sensor._replace(accel=(sensor.accel[0], bad, sensor.accel[2]))
    elif kind == 1:
        sensor = sensor._replace(gyro=(bad, sensor.gyro[1], sensor.gyro[2]))
    elif kind == 2:
        sensor = sensor._replace(mag=(sensor.mag[0], sensor.mag[1], bad))
    elif kind == 3:
        sensor = sensor._replace(pressure_alt=bad, abs_pressure=bad, temperature=bad)
    elif kind == 4:
        sensor = HilSensor(sensor.time_usec, (bad,) * 3, (bad,) * 3, (bad,) * 3, bad, bad, bad)
    elif kind == 5 and gps is not None:
        gps = gps._replace(lat=bad)
    elif kind == 6 and gps is not None:
        gps = gps._replace(velocity=(gps.velocity[0], gps.velocity[1], bad))
    elif kind == 7 and gps is not None:
        gps = gps._replace(alt=bad, eph=bad, epv=bad)
    return sensor, gps


def test_nan_and_inf_fields_are_ignored(flight):
    sc, rows = flight
    att, pos, vel, _, states = run_estimator(EstimatorParams(), sc, rows, corrupt=_nan_schedule)
    assert all(all_finite(s) for s in states)
    clean_att = run_estimator(EstimatorParams(), sc, rows)[0]
    m = slice(round(CONVERGED / sc.control_period), None)
    # One bad sample in seven (and some GPS fixes lost) barely changes the estimate.
    assert math.sqrt(float(np.mean(att[m] ** 2))) < 1.5 * math.sqrt(float(np.mean(clean_att[m] ** 2))) + 0.05
    assert att[m].max() < 1.5 and pos[m].max() < 0.1 and vel[m].max() < 0.2


def test_an_all_nan_step_keeps_the_previous_estimate(flight):
    sc, rows = flight
    est = Estimator(EstimatorParams(), sc.home, sc.control_period)
    for sensor, gps, _, _ in rows[:1000]:
        prev = est.update(sensor, gps)
    t = rows[1000][0].time_usec
    nan_sensor = HilSensor(t, (NAN,) * 3, (NAN,) * 3, (INF,) * 3, NAN, NAN, NAN)
    nan_gps = HilGps(t, NAN, NAN, NAN, (NAN, INF, -INF), NAN, NAN)
    e = est.update(nan_sensor, nan_gps)
    assert all_finite(e) and e.valid
    # Held: the attitude moves by at most one step of the last good rate, position by one step of velocity.
    assert attitude_error_deg(e.q, prev.q) < 0.1
    assert math.dist(e.position, prev.position) < 0.02
    assert e.gyro_bias == prev.gyro_bias
    # And the next good sample continues normally.
    sensor, gps, truth, _ = rows[1001]
    e = est.update(sensor, gps)
    assert attitude_error_deg(e.q, truth.q) < 1.0


def test_nan_before_initialisation_is_not_used():
    est = Estimator(EstimatorParams(), DEFAULT_HOME, 0.01)
    s = est.update(HilSensor(0, (NAN, 0.0, -9.81), (0.0, 0.0, 0.0), (0.5, -0.8, 0.0), 955.0, 488.0, 20.0), None)
    assert not s.valid and all_finite(s)
    s = est.update(HilSensor(10000, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), (0.5, -0.8, INF), 955.0, 488.0, 20.0), None)
    assert not s.valid and all_finite(s)
    gps = HilGps(20000, DEFAULT_HOME.lat, DEFAULT_HOME.lon, DEFAULT_HOME.alt, (0.0, 0.0, 0.0), 0.01, 0.01)
    s = est.update(HilSensor(20000, (0.0, 0.0, -9.81), (0.0, 0.0, 0.0), (0.5, -0.8, 0.002), 955.0, 488.0, 20.0), gps)
    assert s.valid and all_finite(s)
    assert attitude_error_deg(s.q, (1.0, 0.0, 0.0, 0.0)) < 1e-6
    assert math.dist(s.position, (0.0, 0.0, 0.0)) < 1e-6


_any_float = st.floats(allow_nan=True, allow_infinity=True)
_wild = st.one_of(_any_float, st.floats(-3000.0, 3000.0), st.sampled_from([NAN, INF, -INF, 0.0, 1e300]))
_vec = st.tuples(_wild, _wild, _wild)


@settings(max_examples=60, deadline=None)
@given(
    steps=st.lists(
        st.tuples(_vec, _vec, _vec, _wild, st.one_of(st.none(), st.tuples(_wild, _wild, _wild, _vec))),
        min_size=1,
        max_size=30,
    )
)
def test_garbage_never_produces_nan(flight, steps):
    """Any mix of NaN, inf, huge and random values after a good start: every output stays finite."""
    sc, rows = flight
    est = Estimator(EstimatorParams(), sc.home, sc.control_period)
    for sensor, gps, _, _ in rows[:50]:
        est.update(sensor, gps)
    t = rows[50][0].time_usec
    for i, (acc, gyro, mag, alt, g) in enumerate(steps):
        ts = t + i * 10000
        gps = None if g is None else HilGps(ts, g[0], g[1], g[2], g[3], 0.01, 0.01)
        s = est.update(HilSensor(ts, acc, gyro, mag, 955.0, alt, 20.0), gps)
        assert all_finite(s)
    for sensor, gps, _, _ in rows[50:150]:
        assert all_finite(est.update(sensor, gps))


def test_gps_without_3d_fix_is_ignored(flight):
    sc, rows = flight

    # Lose the fix for two seconds mid-flight (fix_type 1): estimate coasts on IMU and baro, then recovers.
    def corrupt(k, sensor, gps):
        if gps is not None and 1200 <= k < 1400:
            gps = gps._replace(fix_type=1, lat=0.0, lon=0.0)
        return sensor, gps

    att, pos, vel, _, states = run_estimator(EstimatorParams(), sc, rows, corrupt=corrupt)
    assert all(all_finite(s) for s in states)
    assert pos[1200:1400].max() < 0.5  # lat/lon 0 would be thousands of km away: not used
    assert pos[1600:].max() < 0.1 and att[300:].max() < 1.5
