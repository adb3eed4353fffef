"""Tests of hybridplan.symbolic: the CasADi path against the numpy batch path, and its exact
derivatives against central finite differences of the numpy path (in the test only).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import BENCH_H
from strategies import interval as _interval
from strategies import value as _value

from hybridplan import paper
from hybridplan.config import BoundaryConditions
from hybridplan.trajectory.spline import build_batch, n_intervals
from hybridplan.trajectory.symbolic import evaluate_symbolic, spline_function

BENCH_VIA = paper.via()

FAST = settings(max_examples=25, deadline=None)


@st.composite
def batch_cases(draw, max_m: int = 3):
    """``(H (m, n_h), via (n, dof), boundary (2, 3, dof), mode)``; n in 2..7, dof in 1..3."""
    n = draw(st.integers(2, 7))
    dof = draw(st.integers(1, 3))
    mode = draw(st.sampled_from(["free", "midpoint"]))
    m = draw(st.integers(1, max_m))
    n_h = n_intervals(n, mode)
    via = np.array(draw(st.lists(_value, min_size=n * dof, max_size=n * dof))).reshape(n, dof)
    H = np.array(draw(st.lists(_interval, min_size=m * n_h, max_size=m * n_h))).reshape(m, n_h)
    if draw(st.booleans()):
        vals = draw(st.lists(_value, min_size=6 * dof, max_size=6 * dof))
        boundary = BoundaryConditions(*np.array(vals).reshape(6, dof)).as_array(dof)
    else:
        boundary = np.zeros((2, 3, dof))
    return H, via, boundary, mode


def _close(a: np.ndarray, b: np.ndarray, rel: float, floor: float = 0.0) -> None:
    """``|a - b| <= rel * max|b| + floor``.

    The Taylor coefficients are sums of control points times basis values, so each carries an
    absolute rounding error of order ``eps * max|ctrl|`` whatever its own size: ``floor``.
    """
    scale = float(np.abs(b).max()) if b.size else 0.0
    np.testing.assert_allclose(a, b, rtol=0, atol=rel * scale + floor + 1e-300)


# ----------------------------------------------------------------------------------------------
# casadi vs numpy
# ----------------------------------------------------------------------------------------------


@FAST
@given(batch_cases())
def test_symbolic_equals_numpy_batch(case):
    H, via, boundary, mode = case
    m, dof = H.shape[0], via.shape[1]
    sym = evaluate_symbolic(H, via, boundary, mode)
    num = build_batch(H, via, boundary, mode)
    S = via.shape[0] + 1
    assert sym["coeffs"].shape == num.coeffs.shape == (m, S, 6, dof)
    assert sym["intervals"].shape == (m, S)
    assert sym["duration"].shape == (m,)
    assert sym["jerk_rms"].shape == (m, dof)
    assert sym["jerk"].shape == (m,)
    for i in range(m):
        # Relative to the size of each candidate's coefficients, per order (orders differ by
        # powers of the span lengths).
        # Both paths solve a system whose conditioning grows with the interval ratio; a
        # coefficient of one order can be small next to those of other orders.
        floor = 1e-10 * np.abs(num.coeffs[i]).max()
        for r in range(6):
            _close(sym["coeffs"][i, :, r], num.coeffs[i, :, r], 1e-9, floor)
        # The same floor in jerk units (jerk = h**-3 d^3/dx^3): a joint that does not move has
        # a jerk made of rounding noise in both paths.
        jerk_floor = floor / num.intervals[i].min() ** 3
        _close(sym["jerk_rms"][i], num.jerk_rms[i], 1e-9, jerk_floor)
        assert abs(sym["jerk"][i] - num.jerk_objective[i]) <= (
            1e-9 * num.jerk_objective[i] + dof * jerk_floor + 1e-300
        )
    np.testing.assert_allclose(sym["intervals"], num.intervals, rtol=1e-14)
    np.testing.assert_allclose(sym["duration"], num.duration, rtol=1e-14)
    np.testing.assert_allclose(sym["duration"], H.sum(axis=1), rtol=1e-14)


@pytest.mark.parametrize("mode, h", [("free", BENCH_H), ("midpoint", np.array([2.5, 3.0, 2.0]))])
def test_benchmark_symbolic_equals_numpy_with_boundary(mode, h):
    rng = np.random.default_rng(2)
    boundary = rng.uniform(-0.3, 0.3, size=(2, 3, 6))
    H = np.vstack([h, 0.5 * h, 2.0 * h])
    sym = evaluate_symbolic(H, BENCH_VIA, boundary, mode)
    num = build_batch(H, BENCH_VIA, boundary, mode)
    np.testing.assert_allclose(sym["coeffs"], num.coeffs, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sym["jerk"], num.jerk_objective, rtol=1e-9)
    np.testing.assert_allclose(sym["jerk_rms"], num.jerk_rms, rtol=1e-9)
    np.testing.assert_allclose(sym["duration"], num.duration, rtol=1e-14)


def test_spline_function_signature_and_layout():
    n, dof = 4, 6
    fn = spline_function(n, dof, "free")
    assert fn.name_in() == ["h", "via", "boundary"]
    assert fn.name_out() == ["coeffs", "intervals", "duration", "jerk_rms", "jerk"]
    assert fn.size_in(0) == (5, 1)
    assert fn.size_in(1) == (4, 6)
    assert fn.size_in(2) == (6, 6)
    assert fn.size_out(0) == (6 * 5, 6)
    assert fn.size_out(1) == (5, 1)
    # Row order * S + span of "coeffs" is that Taylor coefficient on that span.
    res = fn(BENCH_H, BENCH_VIA, np.zeros((6, 6)))
    coeffs = np.asarray(res[0])
    num = build_batch(BENCH_H[None], BENCH_VIA, np.zeros((2, 3, 6)), "free")
    for order in range(6):
        _close(coeffs[order * 5 : order * 5 + 5], num.coeffs[0, :, order], 1e-9)
    assert float(res[2]) == pytest.approx(BENCH_H.sum(), rel=1e-15)
    assert spline_function(2, 1, "midpoint").size_in(0) == (1, 1)


# ----------------------------------------------------------------------------------------------
# exact derivatives against finite differences
# ----------------------------------------------------------------------------------------------


def _jacobians(n: int, dof: int, mode: str) -> ca.Function:
    """``(h, via, boundary) -> (d S2 / dh, d S1 / dh)`` from the symbolic spline."""
    fn = spline_function(n, dof, mode)
    h = ca.SX.sym("h", n_intervals(n, mode))
    via = ca.SX.sym("via", n, dof)
    bc = ca.SX.sym("bc", 6, dof)
    out = fn(h, via, bc)
    return ca.Function("grads", [h, via, bc], [ca.jacobian(out[4], h), ca.jacobian(out[2], h)])


def _central_differences(h: np.ndarray, via, boundary, mode, rel_step: float = 1e-3) -> np.ndarray:
    """d S2 / dh of the numpy path: central differences with one Richardson step.

    ``D(s)`` errs by ``O(s**2)``; ``(4 D(s/2) - D(s)) / 3`` by ``O(s**4)``. The relatively large
    step matters: with interval ratios near 100 the numpy S2 carries rounding noise of ~1e-11
    relative, which a step of 1e-5 h would amplify to ~1e-5 in the derivative.
    """
    n_h = h.size
    idx = np.arange(n_h)

    def central(steps: np.ndarray) -> np.ndarray:
        H = np.repeat(h[None], 2 * n_h, axis=0)
        H[idx, idx] += steps
        H[n_h + idx, idx] -= steps
        S2 = build_batch(H, via, boundary, mode).jerk_objective
        return (S2[:n_h] - S2[n_h:]) / (2.0 * steps)

    steps = rel_step * h
    return (4.0 * central(steps / 2) - central(steps)) / 3.0


def _grad(h, via, boundary, mode):
    n, dof = via.shape
    grads = _jacobians(n, dof, mode)(h, via, boundary.reshape(6, dof))
    return np.asarray(grads[0]).ravel(), np.asarray(grads[1]).ravel()


@pytest.mark.parametrize("mode, h", [("free", BENCH_H), ("midpoint", np.array([2.5, 3.0, 2.0]))])
def test_benchmark_jerk_gradient_against_finite_differences(mode, h):
    boundary = np.zeros((2, 3, 6))
    g, g_duration = _grad(h, BENCH_VIA, boundary, mode)
    fd = _central_differences(h, BENCH_VIA, boundary, mode)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())
    # S1 = sum(h) in both modes.
    np.testing.assert_allclose(g_duration, np.ones(h.size), atol=1e-14)
    # With zero end conditions S2 is homogeneous of degree -3 in h, so Euler's theorem gives
    # h . grad S2 = -3 S2.
    S2 = build_batch(h[None], BENCH_VIA, boundary, mode).jerk_objective[0]
    assert h @ g == pytest.approx(-3.0 * S2, rel=1e-9)


@FAST
@given(batch_cases(max_m=1))
def test_jerk_gradient_against_finite_differences(case):
    H, via, boundary, mode = case
    h = H[0]
    num = build_batch(H, via, boundary, mode)
    # The RMS jerk's square root is steep where a joint's jerk nearly vanishes, and
    # near there finite differences are meaningless: keep joints that really move.
    if np.any(num.jerk_rms[0] <= 1e-6 * max(1.0, np.abs(num.jerk_rms[0]).max())):
        return
    g, g_duration = _grad(h, via, boundary, mode)
    fd = _central_differences(h, via, boundary, mode)
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max())
    np.testing.assert_allclose(g_duration, np.ones(h.size), atol=1e-14)
    if not np.any(boundary):
        assert h @ g == pytest.approx(-3.0 * num.jerk_objective[0], rel=1e-8)


def test_jerk_gradient_is_finite_when_a_joint_stands_still():
    via = BENCH_VIA.copy()
    via[:, 1] = 0.0  # joint 1 at rest at 0 rad throughout
    boundary = np.zeros((2, 3, 6))
    g, _ = _grad(BENCH_H, via, boundary, "free")
    fd = _central_differences(BENCH_H, via, boundary, "free")
    assert np.all(np.isfinite(g))
    np.testing.assert_allclose(g, fd, rtol=1e-5)
