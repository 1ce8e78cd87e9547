"""X mixer in PX4 quad-X order: 1 front-right (CCW), 2 rear-left (CCW), 3 front-left (CW), 4 rear-right (CW)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.common import mixer as mx
from autopilot.common.airframe import Airframe
from autopilot.control import allocation as al

AF = Airframe()
SETTINGS = settings(max_examples=150, deadline=None)
HOVER = AF.hover_thrust / 4

thrust_st = st.floats(min_value=0.0, max_value=30.0)
torque_st = st.tuples(*([st.floats(min_value=-3.0, max_value=3.0)] * 3))
rotor_st = st.tuples(*([st.floats(min_value=0.0, max_value=10.0)] * 4))


def _wrench_physics(f) -> tuple[float, np.ndarray]:
    """Σ r_i × (0, 0, −f_i) plus drag reaction, from rotor geometry and spin (independent of the module)."""
    l, delta = AF.arm_length, math.radians(AF.arm_half_angle_deg)
    positions = [  # PX4 quad-X, FRD: x forward, y right
        (l * math.cos(delta), l * math.sin(delta)),  # 1 front-right
        (-l * math.cos(delta), -l * math.sin(delta)),  # 2 rear-left
        (l * math.cos(delta), -l * math.sin(delta)),  # 3 front-left
        (-l * math.cos(delta), l * math.sin(delta)),  # 4 rear-right
    ]
    ccw = [True, True, False, False]
    torque = np.zeros(3)
    for (x, y), fi, is_ccw in zip(positions, f, ccw):
        torque += np.cross([x, y, 0.0], [0.0, 0.0, -fi])
        # a rotor spinning CCW seen from above drags the body CW seen from above = +z about FRD's down axis
        torque[2] += (1.0 if is_ccw else -1.0) * AF.yaw_moment_ratio * fi
    return float(sum(f)), torque


@SETTINGS
@given(rotor_st)
def test_wrench_matches_rigid_body_geometry(f) -> None:
    thrust, torque = mx.wrench_from_thrusts(AF, f)
    ref_thrust, ref_torque = _wrench_physics(f)
    assert thrust == pytest.approx(ref_thrust, rel=1e-12, abs=1e-12)
    np.testing.assert_allclose(torque, ref_torque, rtol=1e-12, atol=1e-12)


@SETTINGS
@given(thrust_st, torque_st)
def test_thrusts_from_wrench_inverts_wrench_from_thrusts(thrust, torque) -> None:
    f = mx.thrusts_from_wrench(AF, thrust, torque)
    thrust2, torque2 = mx.wrench_from_thrusts(AF, f)
    assert thrust2 == pytest.approx(thrust, abs=1e-12)
    np.testing.assert_allclose(torque2, torque, atol=1e-12)


@SETTINGS
@given(rotor_st)
def test_wrench_from_thrusts_inverted_by_thrusts_from_wrench(f) -> None:
    thrust, torque = mx.wrench_from_thrusts(AF, f)
    np.testing.assert_allclose(mx.thrusts_from_wrench(AF, thrust, torque), f, atol=1e-12)


def _bump(motors, delta=0.5):
    f = [HOVER] * 4
    for i in motors:
        f[i - 1] += delta
    return tuple(f)


def test_yaw_sign_ccw_motors_1_and_2_give_positive_yaw() -> None:
    thrust, torque = mx.wrench_from_thrusts(AF, _bump((1, 2)))
    assert torque[2] > 0.0
    assert torque[0] == pytest.approx(0.0, abs=1e-12) and torque[1] == pytest.approx(0.0, abs=1e-12)
    assert torque[2] == pytest.approx(2 * 0.5 * AF.yaw_moment_ratio, rel=1e-12)
    _, torque = mx.wrench_from_thrusts(AF, _bump((3, 4)))
    assert torque[2] < 0.0
    # and the allocator asks motors 1 and 2 for a positive yaw command
    f = mx.thrusts_from_wrench(AF, AF.hover_thrust, (0.0, 0.0, 0.05))
    assert f[0] > HOVER and f[1] > HOVER and f[2] < HOVER and f[3] < HOVER
    assert mx.SPIN == (1.0, 1.0, -1.0, -1.0)


def test_roll_sign_right_motors_give_negative_roll() -> None:
    _, torque = mx.wrench_from_thrusts(AF, _bump((1, 4)))
    assert torque[0] < 0.0
    assert torque[0] == pytest.approx(-2 * 0.5 * AF.arm_y, rel=1e-12)
    assert torque[1] == pytest.approx(0.0, abs=1e-12) and torque[2] == pytest.approx(0.0, abs=1e-12)
    f = mx.thrusts_from_wrench(AF, AF.hover_thrust, (0.3, 0.0, 0.0))  # roll right: left rotors (2, 3) up
    assert f[1] > HOVER and f[2] > HOVER and f[0] < HOVER and f[3] < HOVER


def test_pitch_sign_front_motors_give_nose_up() -> None:
    _, torque = mx.wrench_from_thrusts(AF, _bump((1, 3)))
    assert torque[1] > 0.0
    assert torque[1] == pytest.approx(2 * 0.5 * AF.arm_x, rel=1e-12)
    assert torque[0] == pytest.approx(0.0, abs=1e-12) and torque[2] == pytest.approx(0.0, abs=1e-12)
    f = mx.thrusts_from_wrench(AF, AF.hover_thrust, (0.0, 0.3, 0.0))
    assert f[0] > HOVER and f[2] > HOVER and f[1] < HOVER and f[3] < HOVER


def test_position_signs_match_px4_layout() -> None:
    assert mx.POSITION_SIGNS == ((1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0))


def test_max_torque_x_frame() -> None:
    tx, ty, tz = al.max_torque(AF)
    assert tx == pytest.approx(1.556, abs=5e-4)  # docs/vehicle-model.md §2
    assert ty == pytest.approx(1.556, abs=5e-4)
    assert tz == pytest.approx(AF.yaw_moment_ratio * 2 * (4.65 - 0.25), rel=1e-12)
    # achievable at mid collective: exactly at the limits, no clipping
    mid = 2 * (AF.rotor_thrust_min + AF.rotor_thrust_max)
    for axis in range(3):
        torque = [0.0, 0.0, 0.0]
        torque[axis] = (tx, ty, tz)[axis]
        res = al.allocate(AF, mid, tuple(torque))
        assert not res.saturated
        assert min(res.thrusts) == pytest.approx(AF.rotor_thrust_min, abs=1e-9)
        assert max(res.thrusts) == pytest.approx(AF.rotor_thrust_max, abs=1e-9)
        torque[axis] *= 1.01
        assert al.allocate(AF, mid, tuple(torque)).saturated


@SETTINGS
@given(thrust_st, torque_st)
def test_allocate_clips_and_flags_saturation(thrust, torque) -> None:
    raw = mx.thrusts_from_wrench(AF, thrust, torque)
    res = al.allocate(AF, thrust, torque)
    lo, hi = AF.rotor_thrust_min, AF.rotor_thrust_max
    for r, f, c in zip(raw, res.thrusts, res.commands):
        assert lo <= f <= hi
        assert f == min(hi, max(lo, r))
        assert 0.0 <= c <= 1.0
        assert c == pytest.approx(math.sqrt(f / AF.kf) / AF.omega_max, rel=1e-12)
    assert res.saturated == any(r < lo or r > hi for r in raw)


def test_allocate_hover() -> None:
    res = al.allocate(AF, AF.hover_thrust, (0.0, 0.0, 0.0))
    assert not res.saturated
    np.testing.assert_allclose(res.thrusts, [2.4525] * 4, rtol=1e-12)
    np.testing.assert_allclose(res.commands, [math.sqrt(2.4525 / AF.kf) / AF.omega_max] * 4, rtol=1e-12)
    assert math.sqrt(2.4525 / AF.kf) == pytest.approx(437.1, abs=0.1)  # docs/vehicle-model.md §2


def test_allocate_saturation_examples() -> None:
    assert al.allocate(AF, 0.0, (0.0, 0.0, 0.0)).saturated  # every rotor below its 0.25 N floor
    res = al.allocate(AF, 30.0, (0.0, 0.0, 0.0))
    assert res.saturated and res.thrusts == (4.65,) * 4
    assert res.commands[0] == pytest.approx(math.sqrt(4.65 / AF.kf) / AF.omega_max)
