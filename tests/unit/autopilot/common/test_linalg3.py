"""Every linalg3 kernel against numpy on bounded finite floats."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.common import linalg3 as la

SETTINGS = settings(max_examples=150, deadline=None)

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(finite, finite, finite)
mat3 = st.tuples(*([finite] * 9))

# Products of two entries are ≤ 1e6 and sums of three such ≤ 3e6; numpy may sum in another order (or with FMA),
# so agreement is to a few ulp of that scale. Any wrong index or sign is off by the size of an entry.
ATOL = 1e-8
RTOL = 1e-12


def m(a) -> np.ndarray:
    return np.array(a, dtype=float).reshape(3, 3)


def v(a) -> np.ndarray:
    return np.array(a, dtype=float)


def close(ours, ref) -> None:
    ours = np.asarray(ours, dtype=float)
    ref = np.asarray(ref, dtype=float)
    assert ours.shape == ref.shape
    np.testing.assert_allclose(ours, ref, rtol=RTOL, atol=ATOL)


def test_constants() -> None:
    assert la.IDENTITY == tuple(np.eye(3).ravel())
    assert la.ZERO3 == (0.0, 0.0, 0.0)


@SETTINGS
@given(vec3, vec3)
def test_add_sub(a, b) -> None:
    r = la.add(a, b)
    assert isinstance(r, tuple) and len(r) == 3
    close(r, v(a) + v(b))
    close(la.sub(a, b), v(a) - v(b))


@SETTINGS
@given(finite, vec3)
def test_scale(k, a) -> None:
    close(la.scale(k, a), k * v(a))


@SETTINGS
@given(vec3, vec3)
def test_dot_cross(a, b) -> None:
    assert math.isclose(la.dot(a, b), float(np.dot(v(a), v(b))), rel_tol=RTOL, abs_tol=ATOL)
    close(la.cross(a, b), np.cross(v(a), v(b)))


@SETTINGS
@given(vec3)
def test_norm(a) -> None:
    assert math.isclose(la.norm(a), float(np.linalg.norm(v(a))), rel_tol=1e-14, abs_tol=1e-300)


@SETTINGS
@given(vec3, vec3)
def test_hadamard(a, b) -> None:
    close(la.hadamard(a, b), v(a) * v(b))
    close(la.hadamard(a, b), np.diag(v(a)) @ v(b))


@SETTINGS
@given(mat3, vec3)
def test_mat_vec_and_transposed(a, x) -> None:
    r = la.mat_vec(a, x)
    assert len(r) == 3
    close(r, m(a) @ v(x))
    close(la.mat_t_vec(a, x), m(a).T @ v(x))


@SETTINGS
@given(mat3, mat3)
def test_mat_mul_and_mat_mul_t(a, b) -> None:
    r = la.mat_mul(a, b)
    assert isinstance(r, tuple) and len(r) == 9
    close(r, (m(a) @ m(b)).ravel())
    close(la.mat_mul_t(a, b), (m(a) @ m(b).T).ravel())


@SETTINGS
@given(mat3)
def test_transpose_trace(a) -> None:
    assert la.transpose(a) == tuple(m(a).T.ravel())
    assert math.isclose(la.trace(a), float(np.trace(m(a))), rel_tol=RTOL, abs_tol=ATOL)


@SETTINGS
@given(vec3, vec3)
def test_outer(a, b) -> None:
    close(la.outer(a, b), np.outer(v(a), v(b)).ravel())


@SETTINGS
@given(mat3, mat3, finite)
def test_mat_add_scale(a, b, k) -> None:
    r = la.mat_add(a, b)
    assert isinstance(r, tuple) and len(r) == 9
    close(r, (m(a) + m(b)).ravel())
    s = la.mat_scale(k, a)
    assert isinstance(s, tuple) and len(s) == 9
    close(s, (k * m(a)).ravel())


@SETTINGS
@given(vec3)
def test_diag(d) -> None:
    close(la.diag(d), np.diag(v(d)).ravel())


@SETTINGS
@given(finite)
def test_sign(x) -> None:
    assert la.sign(x) == float(np.sign(x))


def test_sign_zero_is_zero() -> None:
    assert la.sign(0.0) == 0.0
    assert la.sign(-0.0) == 0.0
    assert la.sign(5e-324) == 1.0
    assert la.sign(-5e-324) == -1.0


@SETTINGS
@given(finite, finite, finite)
def test_clip(x, lo, hi) -> None:
    if lo > hi:
        lo, hi = hi, lo
    assert la.clip(x, lo, hi) == float(np.clip(x, lo, hi))
