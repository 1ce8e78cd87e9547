"""Plant: integrator accuracy against solve_ivp, conservation laws, hover equilibrium, ground contact."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from autopilot.common.airframe import Airframe
from autopilot.common.mixer import thrusts_from_wrench, wrench_from_thrusts
from autopilot.common.rotations import quat_from_euler_zyx
from sim.plant import Plant, PlantState
from tests.support.helpers import paper_flight, reference_derivative

AF = Airframe()


def _solve(st: PlantState, command, dt, fd=(0, 0, 0), td=(0, 0, 0)):
    y0 = np.concatenate([st.position, st.velocity, st.q, st.omega, st.rotors])
    f = reference_derivative(AF, fd, td)(command)
    sol = solve_ivp(f, (0.0, dt), y0, method="DOP853", rtol=1e-12, atol=1e-12)
    y = sol.y[:, -1]
    y[6:10] /= np.linalg.norm(y[6:10])
    return y


def _angle_between(q1, q2) -> float:
    return 2.0 * math.acos(min(1.0, abs(float(np.dot(q1, q2)))))


def test_one_control_period_matches_solve_ivp_on_paper_flight_states():
    """Issue bound: 1e-6 m, 1e-6 rad, 1e-5 rad/s (body rates), 1e-3 rad/s (rotors), default integrator."""
    log = paper_flight().log
    plant = Plant(AF, 0.01)  # default sub-steps
    rng = np.random.default_rng(7)
    idx = rng.choice(np.arange(1, len(log["t"]) - 1), size=80, replace=False)
    worst = np.zeros(4)
    for k in idx:
        q = log["q"][k] / np.linalg.norm(log["q"][k])
        st = PlantState(
            tuple(log["position"][k]),
            tuple(log["velocity"][k]),
            tuple(q),
            tuple(log["omega"][k]),
            tuple(log["rotors"][k]),
        )
        if st.position[2] > -0.05:
            continue  # ground contact is not an ODE
        command = tuple(log["motor_cmd"][k] * AF.omega_max)
        fd, td = (0.01, -0.015, 0.02), (0.002, -0.001, 0.003)
        got = plant.step(st, command, fd, td).state
        ref = _solve(st, command, 0.01, fd, td)
        worst = np.maximum(
            worst,
            [
                np.max(np.abs(np.array(got.position) - ref[0:3])),
                _angle_between(got.q, ref[6:10]),
                np.max(np.abs(np.array(got.omega) - ref[10:13])),
                np.max(np.abs(np.array(got.rotors) - ref[13:17])),
            ],
        )
    assert worst[0] < 1e-6 and worst[1] < 1e-6 and worst[2] < 1e-5 and worst[3] < 1e-3, worst


def test_accuracy_holds_for_violent_rotor_steps():
    """Far outside the paper flight (rotor commands jumping by hundreds of rad/s) the bound still holds."""
    rng = np.random.default_rng(3)
    plant = Plant(AF, 0.01)
    for _ in range(20):
        q = np.array([1.0, 0, 0, 0]) + 0.2 * rng.normal(size=4)
        q /= np.linalg.norm(q)
        st = PlantState(
            (1.0, 2.0, -5.0),
            tuple(rng.normal(size=3)),
            tuple(q),
            tuple(0.5 * rng.normal(size=3)),
            tuple(rng.uniform(300, 600, 4)),
        )
        command = tuple(rng.uniform(150, 650, 4))
        got = plant.step(st, command).state
        ref = _solve(st, command, 0.01)
        assert np.max(np.abs(np.array(got.position) - ref[0:3])) < 1e-6
        assert _angle_between(got.q, ref[6:10]) < 1e-6
        assert np.max(np.abs(np.array(got.omega) - ref[10:13])) < 1e-5


def _free_body(omega, q=(1.0, 0.0, 0.0, 0.0)):
    return PlantState((0.0, 0.0, -1000.0), (0.0, 0.0, 0.0), q, omega, (0.0, 0.0, 0.0, 0.0))


def test_torque_free_body_conserves_angular_momentum_and_energy():
    J = np.array(AF.inertia)
    plant = Plant(AF, 0.01)
    st = _free_body((1.2, -0.7, 2.0), quat_from_euler_zyx(0.3, -0.2, 1.0))

    def invariants(s):
        w = np.array(s.omega)
        qw, qx, qy, qz = s.q
        R = np.array(
            [
                [1 - 2 * (qy**2 + qz**2), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
                [2 * (qx * qy + qw * qz), 1 - 2 * (qx**2 + qz**2), 2 * (qy * qz - qw * qx)],
                [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx**2 + qy**2)],
            ]
        )
        return R @ (J * w), 0.5 * w @ (J * w)

    h0, e0 = invariants(st)
    for _ in range(1000):  # 10 s of tumbling, rotors off, free fall
        st = plant.step(st, (0.0, 0.0, 0.0, 0.0)).state
    h1, e1 = invariants(st)
    assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) < 1e-7
    assert abs(e1 - e0) / e0 < 1e-7


def test_hover_is_an_equilibrium():
    plant = Plant(AF, 0.01)
    w = math.sqrt(AF.hover_thrust / (4 * AF.kf))
    st = PlantState((0.0, 0.0, -1.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (w, w, w, w))
    for _ in range(1000):
        r = plant.step(st, (w, w, w, w))
        st = r.state
    assert np.allclose(st.position, (0.0, 0.0, -1.0), atol=1e-9)
    assert np.allclose(st.velocity, 0.0, atol=1e-9) and np.allclose(st.omega, 0.0, atol=1e-12)
    assert np.allclose(r.specific_force, (0.0, 0.0, -AF.gravity), atol=1e-9)  # accelerometer reads −g along z_B


def test_vehicle_rests_on_the_ground_and_lifts_off_with_enough_thrust():
    plant = Plant(AF, 0.01)
    st = PlantState(on_ground=True)
    low = math.sqrt(0.8 * AF.hover_thrust / (4 * AF.kf))
    for _ in range(200):
        r = plant.step(st, (low, low, low, low))
        st = r.state
        assert st.position[2] == 0.0 and st.velocity == (0.0, 0.0, 0.0)  # never sinks
    assert r.specific_force == (0.0, 0.0, -AF.gravity)
    high = math.sqrt(1.2 * AF.hover_thrust / (4 * AF.kf))
    for _ in range(100):
        st = plant.step(st, (high, high, high, high)).state
    assert st.position[2] < -0.05 and not st.on_ground


def test_motor_lag_acts_inside_the_step():
    """The rotor speed after one period is the exact first-order response: no one-sample thrust delay."""
    plant = Plant(AF, 0.01)
    st = PlantState((0.0, 0.0, -10.0), rotors=(400.0, 400.0, 400.0, 400.0))
    r = plant.step(st, (500.0, 500.0, 500.0, 500.0)).state
    expected = 500.0 - 100.0 * math.exp(-0.01 / AF.motor_time_constant)
    assert r.rotors == pytest.approx((expected,) * 4, abs=1e-9)
    # and the climb already felt the faster rotors within that period
    still = plant.step(st, (400.0,) * 4).state
    assert r.velocity[2] < still.velocity[2] - 1e-4


def test_allocation_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(100):
        f = tuple(rng.uniform(0.25, 4.65, 4))
        thrust, torque = wrench_from_thrusts(AF, f)
        assert thrusts_from_wrench(AF, thrust, torque) == pytest.approx(f, abs=1e-12)


def test_plant_rejects_invalid_setup():
    with pytest.raises(ValueError):
        Plant(AF, 0.01, substeps=0)
    with pytest.raises(ValueError):
        Airframe(arm_half_angle_deg=0.0)
