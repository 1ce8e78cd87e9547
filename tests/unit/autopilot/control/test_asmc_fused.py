"""asmc._law, the attitude law of one step written out in one frame, gives bit for bit what the paper's equations
give composed one function at a time (rate_error, gibbs, f1, sliding_variable, switching_term, f2, control_law)."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.common.linalg3 import mat_mul_t
from autopilot.common.rotations import dcm_from_quat, quat_normalize
from autopilot.control import asmc


def composed(p, J, Ka, D_tilde, Omega, Omega_bar, dOmega_bar):
    w = asmc.rate_error(D_tilde, Omega_bar, Omega)
    g = asmc.gibbs(D_tilde)
    f1v = asmc.f1(g, w)
    s = asmc.sliding_variable(p.C, g, f1v)
    f2v = asmc.f2(D_tilde, J, Omega_bar, dOmega_bar, w)
    u = asmc.control_law(D_tilde, J, p.C, Ka, g, w, f1v, f2v, asmc.switching_term(p, s))
    return u, s, g


unit = st.floats(-1.0, 1.0, allow_nan=False)
quat = st.tuples(unit, unit, unit, unit).filter(lambda q: sum(x * x for x in q) > 1e-6).map(quat_normalize)
rate = st.floats(-20.0, 20.0, allow_nan=False)
vec = st.tuples(rate, rate, rate)
positive = st.floats(1e-4, 10.0)
params = st.builds(asmc.AsmcParams, C=st.tuples(positive, positive, positive),
                   switching=st.sampled_from(["sign", "boundary_layer"]),
                   boundary_layer=st.floats(1e-3, 0.1))  # fmt: skip


def _same(a, b) -> bool:
    return all(x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b))


@settings(max_examples=500, deadline=None)
@given(params, st.tuples(positive, positive, positive), st.tuples(positive, positive, positive), quat, quat, vec,
       vec, vec)  # fmt: skip
def test_the_fused_law_is_the_composed_equations_bit_for_bit(p, J, Ka, q, q_bar, Omega, Omega_bar, dOmega_bar):
    D_tilde = mat_mul_t(dcm_from_quat(q_bar), dcm_from_quat(q))
    got = asmc._law(p, J, Ka, D_tilde, Omega, Omega_bar, dOmega_bar)
    want = composed(p, J, Ka, D_tilde, Omega, Omega_bar, dOmega_bar)
    for x, y in zip(got, want):
        assert _same(x, y)


def test_the_fused_law_at_half_a_turn_keeps_the_clamped_gibbs_vector():
    p = asmc.AsmcParams()
    D_tilde = dcm_from_quat((0.0, 1.0, 0.0, 0.0))  # ϑ = π: 1 + tr D̃ = 0
    args = (p, (0.01, 0.01, 0.02), p.K0, D_tilde, (0.1, 0.2, 0.3), (0.0, 0.1, 0.0), (1.0, 0.0, 0.0))
    got, want = asmc._law(*args), composed(*args)
    assert all(_same(x, y) for x, y in zip(got, want))
