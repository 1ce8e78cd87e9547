"""A non-finite sample (NaN or infinite rate, attitude or reference) never reaches Ka or the torque command.

Without the guard, s is NaN, ``min(Ka + Γ |s| Ts, ka_max)`` is NaN and stays NaN until the next arming, and the
torque is NaN. With it: Ka keeps its last good value, the torque is zero for that sample, ``invalid`` is set, and
the next good sample continues from the kept state.
"""

from __future__ import annotations

import math

import pytest

from autopilot.common.rotations import dcm_from_quat, quat_from_rotvec
from autopilot.control import asmc

NAN, INF = math.nan, math.inf
J = (0.015, 0.015, 0.02)
TS = 0.01
I3 = dcm_from_quat((1.0, 0.0, 0.0, 0.0))
D_TILT = dcm_from_quat(quat_from_rotvec((0.2, -0.1, 0.05)))
RATES = (0.3, -0.2, 0.1)
ZERO = (0.0, 0.0, 0.0)


def _finite(v) -> bool:
    return all(math.isfinite(x) for x in v)


def _grown(p: asmc.AsmcParams, n: int = 20) -> asmc.AsmcState:
    """A state whose Ka has grown above K0 on good samples."""
    st = asmc.initial_state(p)
    for _ in range(n):
        out, st = asmc.step(p, J, st, D_TILT, RATES, I3, ZERO, ZERO, TS)
        assert not out.invalid
    assert all(k > k0 for k, k0 in zip(st.Ka, p.K0))
    return st


PARAMS = [asmc.AsmcParams.paper(), asmc.AsmcParams(), asmc.AsmcParams(Gamma=(5.0, 5.0, 5.0), ka_max=math.inf)]
NAN_Q = dcm_from_quat((NAN, 0.0, 0.0, 0.0))


@pytest.mark.parametrize("p", PARAMS, ids=["paper", "flight_stack", "fast_uncapped"])
@pytest.mark.parametrize(
    "bad",
    [
        dict(Omega=(NAN, 0.0, 0.0)),
        dict(Omega=(0.0, INF, 0.0)),
        dict(D=NAN_Q),
        dict(D=(NAN,) * 9),
        dict(D_bar=NAN_Q),
        dict(Omega_bar=(0.0, 0.0, NAN)),
        dict(dOmega_bar=(NAN, NAN, NAN)),
        dict(Omega=(1e200, 1e200, 1e200)),  # finite, but s overflows to inf
    ],
    ids=[
        "rate_nan",
        "rate_inf",
        "attitude_nan",
        "dcm_nan",
        "reference_nan",
        "reference_rate_nan",
        "reference_accel_nan",
        "rate_overflow",
    ],
)
def test_a_non_finite_sample_keeps_ka_and_commands_a_finite_torque(p, bad):
    st = _grown(p)
    args = dict(D=D_TILT, Omega=RATES, D_bar=I3, Omega_bar=ZERO, dOmega_bar=ZERO) | bad
    out, st2 = asmc.step(p, J, st, args["D"], args["Omega"], args["D_bar"], args["Omega_bar"], args["dOmega_bar"], TS)
    assert out.invalid
    assert out.torque == (0.0, 0.0, 0.0)  # zero for this sample (asmc.step's docstring says why)
    assert st2.Ka == st.Ka and _finite(st2.Ka)  # the last good gains, exactly
    # The next good sample continues exactly as if the bad one had not happened.
    good, st3 = asmc.step(p, J, st2, D_TILT, RATES, I3, ZERO, ZERO, TS)
    ref, st_ref = asmc.step(p, J, st, D_TILT, RATES, I3, ZERO, ZERO, TS)
    assert not good.invalid and good.torque == ref.torque and st3.Ka == st_ref.Ka


def test_a_persistent_nan_never_poisons_ka():
    p = asmc.AsmcParams.paper()
    st = _grown(p)
    ka = st.Ka
    for _ in range(500):
        out, st = asmc.step(p, J, st, D_TILT, (NAN, NAN, NAN), I3, ZERO, ZERO, TS)
        assert out.invalid and _finite(out.torque)
    assert st.Ka == ka


def test_good_samples_are_not_flagged():
    p = asmc.AsmcParams()
    out, _ = asmc.step(p, J, asmc.initial_state(p), D_TILT, RATES, I3, ZERO, ZERO, TS)
    assert not out.invalid and _finite(out.torque) and out.torque != (0.0, 0.0, 0.0)


def test_large_error_slew_is_kept_over_a_bad_sample():
    p = asmc.AsmcParams()
    st = asmc.initial_state(p)
    D_far = dcm_from_quat(quat_from_rotvec((0.0, 0.0, math.radians(120.0))))
    out, st = asmc.step(p, J, st, D_far, ZERO, I3, ZERO, ZERO, TS)
    assert out.large_error and st.slew is not None
    bad, st2 = asmc.step(p, J, st, D_far, (NAN, 0.0, 0.0), I3, ZERO, ZERO, TS)
    assert bad.invalid and bad.large_error and st2 == st  # nothing advanced on a sample that could not be used


@pytest.mark.parametrize("s", [(NAN, 0.1, 0.1), (0.1, INF, 0.1), (NAN, NAN, NAN)])
def test_adapt_keeps_the_last_good_gain_when_the_update_is_not_finite(s):
    """Eq. (25), one sample: ``min(NaN, cap)`` is NaN in Python, so the guard cannot be the cap."""
    p = asmc.AsmcParams.paper()  # no cap at all
    ka = (0.2, 0.3, 0.4)
    new = asmc.adapt(p, ka, s, TS)
    for k_new, k_old, si, g in zip(new, ka, s, p.Gamma):
        assert k_new == (k_old if not math.isfinite(si) else k_old + g * abs(si) * TS)
    assert asmc.adapt(p, ka, (0.1, 0.1, 0.1), NAN) == ka  # a NaN interval, too
    # With the flight stack's cap, an infinite s_i would otherwise jump Ka_i to the cap: kept, too.
    capped = asmc.adapt(asmc.AsmcParams(), ka, s, TS)
    assert capped == tuple(k if not math.isfinite(si) else k + 0.01 * abs(si) * TS for k, si in zip(ka, s))
