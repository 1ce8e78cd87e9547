"""The attitude reference model: consistent feed-forward, continuous acceleration, limits, noise rejection."""

import itertools
import math

import numpy as np
import pytest

from autopilot.common.linalg3 import mat_mul_t
from autopilot.common.rotations import (
    dcm_from_quat,
    quat_from_euler_zyx,
    quat_from_rotvec,
    quat_mul,
    rotation_angle,
    rotvec_from_quat,
)
from autopilot.control import asmc, reference
from tests.support.helpers import paper_flight

P = reference.ReferenceParams()
DT = 0.01


def _run(commands, q0=(1.0, 0.0, 0.0, 0.0)):
    st = reference.restart(q0)
    out = []
    for qc in commands:
        out.append(st)
        st = reference.step(P, st, qc, DT)
    return out


def test_restart_puts_the_asmc_on_its_sliding_surface():
    q = quat_from_euler_zyx(0.1, -0.05, 2.0)
    w = (0.2, -0.1, 0.3)
    st = reference.restart(q, w)
    out, _ = asmc.step(
        asmc.AsmcParams.paper(),
        (0.015, 0.015, 0.02),
        asmc.initial_state(asmc.AsmcParams.paper()),
        dcm_from_quat(q),
        w,
        dcm_from_quat(st.q),
        st.rate,
        st.accel,
        DT,
    )
    assert np.allclose(out.s, 0.0, atol=1e-15)


def test_rate_and_acceleration_are_the_derivatives_of_the_attitude():
    """Ω̄ is the body rate of D̄ and dΩ̄/dt the derivative of Ω̄, up to the central differences' own error."""
    cmd = quat_from_euler_zyx(0.3, -0.2, 0.8)
    states = _run([cmd] * 200)
    acc = np.array([s.accel for s in states])
    jerk = np.diff(acc, axis=0) / DT  # constant within each step by construction
    for k in range(1, 150):
        a, b, c = states[k - 1], states[k], states[k + 1]
        # log(q_{k-1}* q_{k+1}) / 2dt = Ω̄_k + O(dt² · jerk)
        rv = np.array(rotvec_from_quat(quat_mul((a.q[0], -a.q[1], -a.q[2], -a.q[3]), c.q))) / (2 * DT)
        tol = DT**2 / 6 * np.max(np.abs(jerk[k - 1 : k + 1])) * 1.5 + 1e-6
        assert np.allclose(rv, b.rate, rtol=0, atol=tol), k
        # (Ω̄_{k+1} − Ω̄_{k−1}) / 2dt = dΩ̄/dt_k + (j_k − j_{k−1}) dt / 4 exactly for piecewise-constant jerk
        fd = (np.array(c.rate) - np.array(a.rate)) / (2 * DT)
        assert np.allclose(fd - (jerk[k] - jerk[k - 1]) * DT / 4, b.accel, rtol=0, atol=1e-9), k


def test_acceleration_is_continuous_and_limits_hold():
    cmd = quat_from_euler_zyx(0.0, 0.0, 3.0)  # a 172° yaw step
    states = _run([cmd] * 600)
    acc = np.array([s.accel for s in states])
    rate = np.array([s.rate for s in states])
    jerk = np.abs(np.diff(acc, axis=0)) / DT
    assert np.max(jerk) <= 3 * P.bandwidth * 2 * max(P.accel_max)
    assert np.all(np.abs(rate) <= np.array(P.rate_max) * 1.05)
    assert np.all(np.abs(acc) <= np.array(P.accel_max) * 1.05)
    final = rotation_angle(mat_mul_t(dcm_from_quat(cmd), dcm_from_quat(states[-1].q)))
    assert final < math.radians(0.1)


def test_small_steps_settle_like_a_triple_pole():
    cmd = quat_from_rotvec((0.02, 0.0, 0.0))
    states = _run([cmd] * 300)
    roll = np.array([rotvec_from_quat(s.q)[0] for s in states])
    t = np.arange(len(roll)) * DT
    p = P.bandwidth
    expected = 0.02 * (1 - np.exp(-p * t) * (1 + p * t + (p * t) ** 2 / 2))
    assert np.max(np.abs(roll - expected)) < 0.02 * 0.02


def test_feed_forward_is_not_noise_dominated():
    """Noisy raw commands (0.3° white noise per axis, about what estimated feedback gives the position loop) leave
    dΩ̄/dt close to its clean value; differentiating the raw command, as IMAV-M would, is noise-dominated."""
    q_cmd = paper_flight().log["q_cmd"]
    rng = np.random.default_rng(5)
    noisy = [tuple(quat_mul(tuple(q), quat_from_rotvec(tuple(rng.normal(0.0, math.radians(0.3), 3))))) for q in q_cmd]
    clean = _run([tuple(q) for q in q_cmd], tuple(q_cmd[0]))
    dirty = _run(noisy, tuple(q_cmd[0]))
    a_clean = np.array([s.accel for s in clean])[200:]
    a_dirty = np.array([s.accel for s in dirty])[200:]
    ratio_model = np.sqrt(np.mean((a_dirty - a_clean) ** 2)) / np.sqrt(np.mean(a_clean**2))

    def naive_accel(qs):
        qs = np.array(qs)
        rates = (
            np.array(
                [rotvec_from_quat(quat_mul((a[0], -a[1], -a[2], -a[3]), tuple(b))) for a, b in itertools.pairwise(qs)]
            )
            / DT
        )
        return np.diff(rates, axis=0) / DT

    n_clean = naive_accel(q_cmd)[200:]
    n_dirty = naive_accel(noisy)[200:]
    # same yardstick for both: the angular acceleration the clean reference actually asks for
    ratio_naive = np.sqrt(np.mean((n_dirty - n_clean) ** 2)) / np.sqrt(np.mean(a_clean**2))
    assert ratio_model < 0.5
    assert ratio_naive > 100 * ratio_model


@pytest.mark.parametrize("bad", [dict(bandwidth=0.0), dict(rate_max=(1.0, 0.0, 1.0)), dict(accel_max=(-1, 1, 1))])
def test_invalid_parameters_are_refused(bad):
    with pytest.raises(ValueError):
        reference.ReferenceParams(**bad)
