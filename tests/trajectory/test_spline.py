"""Tests of hybridplan.spline: properties of the via-point quintic and independent computations.

Nothing here is a number copied from the code's own output. References are the definition of the
construction (interpolation, end conditions, C4 continuity), scipy (BSpline evaluation,
adaptive quadrature), a hand-written evaluation of the local Taylor form, and exact laws such as
time scaling.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad_vec
from scipy.interpolate import BSpline, make_interp_spline
from strategies import BENCH_H
from strategies import interval as _interval
from strategies import value as _value

from hybridplan import paper
from hybridplan.config import BoundaryConditions
from hybridplan.errors import InvalidInput
from hybridplan.trajectory.spline import NumpyBatch, ViaPointSpline, build, build_batch

BENCH_VIA = paper.via()
BENCH_H_MID = np.array([2.5, 3.0, 2.0])  # midpoint mode: n - 1 = 3 intervals

FAST = settings(max_examples=30, deadline=None)


# ----------------------------------------------------------------------------------------------
# strategies and independent references
# ----------------------------------------------------------------------------------------------


@st.composite
def spline_cases(draw, with_boundary: bool = False, n_max: int = 7, dof_max: int = 3):
    """``(via (n, dof), h (n_h,), mode, BoundaryConditions)`` with n in 2..n_max."""
    n = draw(st.integers(2, n_max))
    dof = draw(st.integers(1, dof_max))
    mode = draw(st.sampled_from(["free", "midpoint"]))
    via = np.array(draw(st.lists(_value, min_size=n * dof, max_size=n * dof))).reshape(n, dof)
    n_h = n + 1 if mode == "free" else n - 1
    h = np.array(draw(st.lists(_interval, min_size=n_h, max_size=n_h)))
    if with_boundary:
        vals = np.array(draw(st.lists(_value, min_size=6 * dof, max_size=6 * dof))).reshape(6, dof)
        bc = BoundaryConditions(*vals)
    else:
        bc = BoundaryConditions()
    return via, h, mode, bc


def taylor_derivative(spline: ViaPointSpline, span: int, x: np.ndarray, r: int) -> np.ndarray:
    """``d^r q / dt^r`` on ``span`` at local ``x`` from ``spline.coeffs``, written out by hand.

    Returns ``(len(x), dof)``.
    """
    b = spline.coeffs[span]  # (6, dof)
    h = spline.intervals[span]
    x = np.asarray(x, dtype=float)
    out = np.zeros((x.size, b.shape[1]))
    for k in range(r, 6):
        falling = math.factorial(k) / math.factorial(k - r)
        out += falling * np.outer(x ** (k - r), b[k])
    return out / h**r


def derivative_scale(spline: ViaPointSpline, r: int) -> float:
    """An upper bound on ``max |q^(r)|`` from the Taylor coefficients; the unit for tolerances."""
    total = 0.0
    for s in range(spline.coeffs.shape[0]):
        b = spline.coeffs[s]
        bound = (
            sum(math.factorial(k) / math.factorial(k - r) * np.abs(b[k]) for k in range(r, 6))
            / spline.intervals[s] ** r
        )
        total = max(total, float(np.max(bound)))
    return max(total, 1e-300)


def order_tolerance(spline: ViaPointSpline, r: int) -> float:
    """Tolerance for order-``r`` values from the Taylor form (or scipy's de Boor recursion).

    The coefficients are sums of control points times basis derivatives, so in local units they
    carry an absolute rounding error of order ``eps * max|ctrl|``; a time derivative divides that
    by ``h_s**r``, which dominates on a short span next to long ones (interval ratio ~100).
    """
    noise = np.abs(spline.control_points).max() / spline.intervals.min() ** r
    return 1e-9 * derivative_scale(spline, r) + 1e-12 * noise


def left_limits(spline: ViaPointSpline, index: int, nu: int) -> np.ndarray:
    """Left limit of derivative ``nu`` at knot ``spline.knots[index]`` computed by scipy.

    scipy evaluates at a knot from the right. The reflected spline ``p(s) = q(T - s)`` has the
    reversed knots ``T - t[::-1]`` and reversed coefficients, and its right limit at ``T - tau``
    is ``(-1)**nu`` times the left limit of ``q`` at ``tau``.
    """
    T = spline.duration
    t = spline.knots
    rev = BSpline(T - t[::-1], spline.control_points[::-1], 5)
    return (-1) ** nu * rev(rev.t[len(t) - 1 - index], nu)


# ----------------------------------------------------------------------------------------------
# interpolation and end conditions
# ----------------------------------------------------------------------------------------------


def test_benchmark_passes_through_via_points_in_both_modes():
    for h, mode in ((BENCH_H, "free"), (BENCH_H_MID, "midpoint")):
        s = ViaPointSpline(BENCH_VIA, h, mode)
        assert s.via_times.shape == (4,)
        np.testing.assert_allclose(s(s.via_times), BENCH_VIA, rtol=0, atol=1e-9)
        # The time sequence is strictly increasing and sums to the duration.
        assert np.all(np.diff(s.times) > 0)
        assert s.times[0] == 0.0
        assert s.duration == pytest.approx(h.sum(), rel=1e-14)
        assert s.times[-1] == pytest.approx(s.duration, rel=1e-14)


@FAST
@given(spline_cases(with_boundary=True))
def test_passes_through_every_via_point(case):
    via, h, mode, bc = case
    s = ViaPointSpline(via, h, mode, bc)
    n = via.shape[0]
    assert s.times.shape == (n + 2,)
    assert s.via_times.shape == (n,)
    assert s.intervals.shape == (n + 1,)
    np.testing.assert_allclose(s.times, np.concatenate([[0.0], np.cumsum(s.intervals)]))
    # The real via times are the sequence without the two virtual points (2nd and 2nd-last).
    np.testing.assert_array_equal(s.via_times, s.times[[0, *range(2, n), n + 1]])
    scale = max(1.0, float(np.abs(s.control_points).max()))
    np.testing.assert_allclose(s(s.via_times), via, rtol=0, atol=1e-9 * scale)


@FAST
@given(spline_cases(with_boundary=True))
def test_control_points_equal_scipy_interpolation_with_the_same_knots(case):
    """scipy's make_interp_spline solves the same N x N system independently: interpolation at
    the real via times plus derivatives 1..3 at both ends, on the documented knot vector."""
    via, h, mode, bc = case
    s = ViaPointSpline(via, h, mode, bc)
    want = bc.as_array(via.shape[1])
    knots = np.concatenate([np.zeros(6), s.times[1:-1], np.full(6, s.duration)])
    ends = tuple([(order, want[side, order - 1]) for order in (1, 2, 3)] for side in (0, 1))
    ref = make_interp_spline(s.via_times, via, k=5, t=knots, bc_type=ends)
    scale = max(1.0, float(np.abs(ref.c).max()))
    np.testing.assert_allclose(s.control_points, ref.c, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(s.knots, knots, rtol=0, atol=1e-13 * s.duration)


def test_zero_end_conditions_by_default():
    s = ViaPointSpline(BENCH_VIA, BENCH_H)
    for nu in (1, 2, 3):
        scale = derivative_scale(s, nu)
        for t in (0.0, s.duration):
            np.testing.assert_allclose(s(t, nu), 0.0, atol=1e-10 * scale)


@FAST
@given(spline_cases(with_boundary=True))
def test_end_conditions_match_the_given_boundary(case):
    via, h, mode, bc = case
    s = ViaPointSpline(via, h, mode, bc)
    want = bc.as_array(via.shape[1])  # (2, 3, dof) [start, end] x [v, a, j]
    for nu in (1, 2, 3):
        tol = order_tolerance(s, nu) + 1e-9
        np.testing.assert_allclose(s(0.0, nu), want[0, nu - 1], rtol=0, atol=tol)
        np.testing.assert_allclose(s(s.duration, nu), want[1, nu - 1], rtol=0, atol=tol)
        # The hand-evaluated Taylor form agrees at both ends too.
        last = s.coeffs.shape[0] - 1
        np.testing.assert_allclose(taylor_derivative(s, 0, [0.0], nu)[0], want[0, nu - 1], atol=tol)
        np.testing.assert_allclose(
            taylor_derivative(s, last, [1.0], nu)[0], want[1, nu - 1], atol=tol
        )


# ----------------------------------------------------------------------------------------------
# continuity and the local Taylor form
# ----------------------------------------------------------------------------------------------


def _check_continuity(s: ViaPointSpline) -> np.ndarray:
    """Assert C4 at every interior knot both ways; return the derivative-5 jumps ``(S-1, dof)``."""
    S = s.coeffs.shape[0]
    for r in range(5):
        tol = order_tolerance(s, r)
        for span in range(1, S):
            left = taylor_derivative(s, span - 1, [1.0], r)[0]
            right = taylor_derivative(s, span, [0.0], r)[0]
            np.testing.assert_allclose(left, right, rtol=0, atol=tol, err_msg=f"order {r}")
            # scipy, independently of the coefficients: right limit at the knot, left limit by
            # reflection.
            index = 5 + span
            tau = s.knots[index]
            np.testing.assert_allclose(left_limits(s, index, r), s(tau, r), rtol=0, atol=tol)
            np.testing.assert_allclose(s(tau, r), right, rtol=0, atol=tol)
    jumps = np.array(
        [
            taylor_derivative(s, span, [0.0], 5)[0] - taylor_derivative(s, span - 1, [1.0], 5)[0]
            for span in range(1, S)
        ]
    )
    return jumps


def test_benchmark_is_c4_and_derivative_5_jumps():
    for h, mode in ((BENCH_H, "free"), (BENCH_H_MID, "midpoint")):
        s = ViaPointSpline(BENCH_VIA, h, mode)
        jumps = _check_continuity(s)
        # Derivative 5 is piecewise constant and not continuous (a C5 quintic would be one
        # polynomial): its jumps are of the order of the derivative itself.
        assert np.abs(jumps).max() > 1e-2 * derivative_scale(s, 5)
        # scipy sees the same jumps.
        idx = 5 + np.arange(1, s.coeffs.shape[0])
        scipy_jumps = np.array([s(s.knots[i], 5) - left_limits(s, i, 5) for i in idx])
        np.testing.assert_allclose(scipy_jumps, jumps, atol=1e-8 * derivative_scale(s, 5))


@FAST
@given(spline_cases(with_boundary=True))
def test_continuity_of_derivatives_0_to_4(case):
    via, h, mode, bc = case
    _check_continuity(ViaPointSpline(via, h, mode, bc))


@FAST
@given(spline_cases(with_boundary=True))
def test_taylor_coefficients_reproduce_scipy_on_every_span(case):
    via, h, mode, bc = case
    s = ViaPointSpline(via, h, mode, bc)
    x = np.linspace(0.0, 1.0, 17)
    for span in range(s.coeffs.shape[0]):
        t = np.minimum(s.times[span] + x * s.intervals[span], s.duration)
        for r in range(5):
            tol = order_tolerance(s, r)
            np.testing.assert_allclose(
                taylor_derivative(s, span, x, r), s(t, r), rtol=0, atol=tol, err_msg=f"order {r}"
            )
        # Derivative 5 is constant on the open span: compare away from the knots.
        inner = np.minimum(
            s.times[span] + np.array([0.25, 0.5, 0.75]) * s.intervals[span], s.duration
        )
        np.testing.assert_allclose(
            taylor_derivative(s, span, [0.25, 0.5, 0.75], 5),
            s(inner, 5),
            rtol=0,
            atol=order_tolerance(s, 5),
        )


# ----------------------------------------------------------------------------------------------
# time scaling
# ----------------------------------------------------------------------------------------------


@FAST
@given(spline_cases(with_boundary=True), st.floats(0.2, 5.0))
def test_time_scaling_law(case, c):
    """q_c(c t) = q(t) when every interval is scaled by c (and the end rates by c**-r).

    Hence the r-th derivative scales by c**-r and the RMS jerk by c**-3.
    """
    via, h, mode, bc = case
    dof = via.shape[1]
    arr = bc.as_array(dof)
    scaled_bc = BoundaryConditions(
        arr[0, 0] / c,
        arr[0, 1] / c**2,
        arr[0, 2] / c**3,
        arr[1, 0] / c,
        arr[1, 1] / c**2,
        arr[1, 2] / c**3,
    )
    s = ViaPointSpline(via, h, mode, bc)
    sc = ViaPointSpline(via, c * h, mode, scaled_bc)
    assert sc.duration == pytest.approx(c * s.duration, rel=1e-13)
    np.testing.assert_allclose(sc.times, c * s.times, rtol=1e-13, atol=1e-13 * sc.duration)
    t = np.linspace(0.0, s.duration, 41)
    tc = np.minimum(c * t, sc.duration)
    for r in range(5):
        tol = 10 * order_tolerance(s, r)
        np.testing.assert_allclose(
            c**r * sc(tc, r), s(t, r), rtol=0, atol=tol, err_msg=f"order {r}"
        )
    np.testing.assert_allclose(
        sc.jerk_rms * c**3, s.jerk_rms, rtol=1e-8, atol=1e-10 * derivative_scale(s, 3)
    )
    assert sc.jerk_objective * c**3 == pytest.approx(
        s.jerk_objective, rel=1e-8, abs=1e-10 * derivative_scale(s, 3)
    )


def test_time_scaling_of_the_benchmark_jerk_objective():
    s = ViaPointSpline(BENCH_VIA, BENCH_H)
    for c in (0.5, 2.0, 3.0):
        sc = ViaPointSpline(BENCH_VIA, c * BENCH_H)
        assert sc.jerk_objective == pytest.approx(s.jerk_objective / c**3, rel=1e-10)
        assert sc.duration == pytest.approx(c * s.duration, rel=1e-14)


# ----------------------------------------------------------------------------------------------
# virtual points
# ----------------------------------------------------------------------------------------------


@FAST
@given(spline_cases())
def test_midpoint_mode_puts_virtual_points_mid_interval(case):
    via, _, _, _ = case
    n = via.shape[0]
    h = np.linspace(0.3, 2.0, n - 1)
    s = ViaPointSpline(via, h, "midpoint")
    np.testing.assert_allclose(s.via_times, np.concatenate([[0.0], np.cumsum(h)]), rtol=1e-14)
    vt = s.via_times
    if n == 2:
        # One real interval: the virtual points sit at its thirds.
        np.testing.assert_allclose(s.times, [0.0, h[0] / 3, 2 * h[0] / 3, h[0]], rtol=1e-14)
    else:
        assert s.times[1] == pytest.approx(vt[1] / 2, rel=1e-14)
        assert s.times[-2] == pytest.approx((vt[-2] + vt[-1]) / 2, rel=1e-14)
    # Midpoint mode is the free mode with the corresponding intervals.
    free = ViaPointSpline(via, s.intervals, "free")
    np.testing.assert_allclose(
        free.coeffs, s.coeffs, rtol=1e-12, atol=1e-12 * np.abs(s.coeffs).max()
    )


def test_free_mode_places_virtual_points_where_asked():
    s = ViaPointSpline(BENCH_VIA, BENCH_H)
    np.testing.assert_allclose(s.times, np.concatenate([[0.0], np.cumsum(BENCH_H)]), rtol=1e-15)
    assert s.times[1] == pytest.approx(0.7) and s.times[-2] == pytest.approx(8.0)
    np.testing.assert_allclose(s.via_times, [0.0, 3.0, 6.1, 8.9], rtol=1e-14)  # hand sums of h


# ----------------------------------------------------------------------------------------------
# jerk objective
# ----------------------------------------------------------------------------------------------


def _quad_jerk_rms(s: ViaPointSpline) -> np.ndarray:
    """sqrt(1/T int jerk^2 dt) per joint by scipy adaptive quadrature of scipy's jerk, per span."""
    jerk = s.to_bspline().derivative(3)
    floor = 1e-14 * derivative_scale(s, 3) ** 2 + 1e-200  # so that zero jerk converges
    total = np.zeros(s.dof)
    for a, b in zip(s.times[:-1], s.times[1:], strict=True):
        value, _ = quad_vec(lambda t: jerk(t) ** 2, a, b, epsabs=floor * (b - a), epsrel=1e-12)
        total += value
    return np.sqrt(total / s.duration)


def test_benchmark_jerk_objective_against_quadrature_and_simpson():
    from scipy.integrate import simpson

    s = ViaPointSpline(BENCH_VIA, BENCH_H)
    want = _quad_jerk_rms(s)
    np.testing.assert_allclose(s.jerk_rms, want, rtol=1e-9)
    assert s.jerk_objective == pytest.approx(want.sum(), rel=1e-9)
    # A 10^5-point Simpson rule over the whole motion: the kinks of the squared jerk at the knots
    # limit it to about step**2 accuracy.
    t = np.linspace(0.0, s.duration, 100_001)
    simpson_rms = np.sqrt(simpson(s(t, 3) ** 2, x=t, axis=0) / s.duration)
    np.testing.assert_allclose(s.jerk_rms, simpson_rms, rtol=1e-6)


@FAST
@given(spline_cases(with_boundary=True))
def test_jerk_objective_against_quadrature(case):
    via, h, mode, bc = case
    s = ViaPointSpline(via, h, mode, bc)
    want = _quad_jerk_rms(s)
    atol = 1e-10 * derivative_scale(s, 3)
    np.testing.assert_allclose(s.jerk_rms, want, rtol=1e-8, atol=atol)
    assert s.jerk_objective == pytest.approx(want.sum(), rel=1e-8, abs=s.dof * atol)


# ----------------------------------------------------------------------------------------------
# sampling and export
# ----------------------------------------------------------------------------------------------


@FAST
@given(spline_cases(), st.floats(0.01, 3.0))
def test_sample_is_uniform_and_includes_both_ends(case, dt):
    via, h, mode, bc = case
    s = ViaPointSpline(via, h, mode, bc)
    out = s.sample(dt)
    t = out.t
    assert t[0] == 0.0
    assert t[-1] == s.duration
    steps = np.diff(t)
    assert np.all(steps > 0)
    np.testing.assert_allclose(steps[:-1], dt, rtol=1e-9)
    assert steps[-1] <= dt * (1 + 1e-9)
    # Nothing left out: the grid cannot stop a whole step before the end.
    assert len(t) >= math.floor(s.duration / dt) + 1
    for name, nu in (("position", 0), ("velocity", 1), ("acceleration", 2), ("jerk", 3)):
        values = getattr(out, name)
        assert values.shape == (len(t), s.dof)
        np.testing.assert_array_equal(values, s(t, nu))


@pytest.mark.parametrize(
    "h, dt", [([0.5, 0.05, 0.05], 0.01), ([1 / 3, 1 / 3, 1 / 3], 1.0 / (10.0 + 1e-9))]
)
def test_sample_includes_end_time_when_grid_falls_just_short(h, dt):
    s = ViaPointSpline([[0.0], [1.0]], h)
    t = s.sample(dt).t
    assert t[-1] == s.duration


def test_sample_rejects_bad_step():
    s = ViaPointSpline(BENCH_VIA, BENCH_H)
    for dt in (0.0, -0.1, math.nan, math.inf):
        with pytest.raises(InvalidInput, match="dt"):
            s.sample(dt)


@FAST
@given(spline_cases(with_boundary=True))
def test_to_bspline_equals_the_spline(case):
    via, h, mode, bc = case
    s = ViaPointSpline(via, h, mode, bc)
    b = s.to_bspline()
    assert isinstance(b, BSpline)
    assert b.k == 5
    n = via.shape[0]
    assert b.c.shape == (n + 6, via.shape[1])
    assert b.t.shape == (n + 12,)
    # Clamped knots: both ends six times, every interior time of the sequence once.
    np.testing.assert_array_equal(b.t[:6], 0.0)
    np.testing.assert_array_equal(b.t[-6:], s.duration)
    np.testing.assert_allclose(b.t[6:-6], s.times[1:-1], rtol=1e-13, atol=1e-13 * s.duration)
    t = np.linspace(0.0, s.duration, 101)
    for nu in range(5):
        np.testing.assert_array_equal(b(t, nu), s(t, nu))
    # The export is a copy: changing it does not change the spline.
    before = s(t)
    b.c[:] = 0.0
    np.testing.assert_array_equal(s(t), before)


def test_call_shapes():
    s = ViaPointSpline(BENCH_VIA, BENCH_H)
    assert s(1.0).shape == (6,)
    assert s([0.0, 1.0, 2.0], 2).shape == (3, 6)
    assert s.dof == 6
    assert s.coeffs.shape == (5, 6, 6)
    assert s.control_points.shape == (10, 6)
    assert s.jerk_rms.shape == (6,)
    assert isinstance(s.jerk_objective, float)


# ----------------------------------------------------------------------------------------------
# errors
# ----------------------------------------------------------------------------------------------


def test_fewer_than_two_via_points():
    with pytest.raises(InvalidInput, match="at least 2"):
        ViaPointSpline([[0.1, 0.2]], [1.0, 1.0])
    with pytest.raises(ValueError):  # InvalidInput refines ValueError
        ViaPointSpline(np.zeros((0, 2)), [1.0])


def test_wrong_interval_length_names_both_lengths():
    with pytest.raises(InvalidInput, match=r"\(5,\).*\(3,\)"):
        ViaPointSpline(BENCH_VIA, [1.0, 2.0, 3.0])
    with pytest.raises(InvalidInput, match=r"\(3,\).*\(5,\)"):
        ViaPointSpline(BENCH_VIA, BENCH_H, "midpoint")


@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_non_positive_interval(bad):
    h = BENCH_H.copy()
    h[2] = bad
    with pytest.raises(InvalidInput, match="positive"):
        ViaPointSpline(BENCH_VIA, h)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_input(bad):
    via = BENCH_VIA.copy()
    via[1, 3] = bad
    with pytest.raises(InvalidInput, match="finite"):
        ViaPointSpline(via, BENCH_H)
    h = BENCH_H.copy()
    h[0] = bad
    with pytest.raises(InvalidInput, match="finite|positive"):
        ViaPointSpline(BENCH_VIA, h)


def test_unknown_mode():
    with pytest.raises(InvalidInput, match="mode"):
        ViaPointSpline(BENCH_VIA, BENCH_H, "middle")


@pytest.mark.parametrize("t", [-1e-9, -1.0, 9.0 + 1e-6, 100.0, math.nan, [0.5, 9.5]])
def test_time_outside_the_motion(t):
    s = ViaPointSpline(BENCH_VIA, BENCH_H)
    assert s.duration == pytest.approx(8.9)
    with pytest.raises(InvalidInput, match=r"\[0, "):
        s(t)


@pytest.mark.parametrize("nu", [-1, 6, 1.5, "1"])
def test_derivative_order_out_of_range(nu):
    s = ViaPointSpline(BENCH_VIA, BENCH_H)
    with pytest.raises(InvalidInput, match="nu"):
        s(1.0, nu)


def test_times_at_both_ends_are_accepted():
    s = ViaPointSpline(BENCH_VIA, BENCH_H)
    np.testing.assert_allclose(s(0.0), BENCH_VIA[0], atol=1e-12)
    np.testing.assert_allclose(s(s.duration), BENCH_VIA[-1], atol=1e-12)


# ----------------------------------------------------------------------------------------------
# batch vs single
# ----------------------------------------------------------------------------------------------


@FAST
@given(spline_cases(with_boundary=True), st.integers(1, 4), st.randoms(use_true_random=False))
def test_build_batch_equals_single_splines(case, m, rnd):
    via, h, mode, bc = case
    rng = np.random.default_rng(rnd.randrange(2**32))
    H = np.vstack([h, rng.uniform(0.05, 5.0, size=(m - 1, h.size))])
    out = build_batch(H, via, bc.as_array(via.shape[1]), mode)
    S, dof = via.shape[0] + 1, via.shape[1]
    assert out.coeffs.shape == (m, S, 6, dof)
    assert out.intervals.shape == (m, S)
    assert out.duration.shape == (m,)
    assert out.jerk_rms.shape == (m, dof)
    assert out.jerk_objective.shape == (m,)
    assert out.control_points.shape == (m, via.shape[0] + 6, dof)
    for i in range(m):
        s = ViaPointSpline(via, H[i], mode, bc)
        cscale = np.abs(s.coeffs).max() + 1e-300
        np.testing.assert_allclose(out.coeffs[i], s.coeffs, rtol=1e-12, atol=1e-12 * cscale)
        np.testing.assert_allclose(out.intervals[i], s.intervals, rtol=1e-15)
        assert out.duration[i] == pytest.approx(s.duration, rel=1e-15)
        np.testing.assert_allclose(out.jerk_rms[i], s.jerk_rms, rtol=1e-12, atol=1e-300)
        assert out.jerk_objective[i] == pytest.approx(s.jerk_objective, rel=1e-12, abs=1e-300)
        pscale = np.abs(s.control_points).max() + 1e-300
        np.testing.assert_allclose(out.control_points[i], s.control_points, atol=1e-12 * pscale)
        # And the batch row, put into a scipy BSpline, interpolates the via-points.
        knots = np.concatenate([np.zeros(6), s.times[1:-1], np.full(6, s.duration)])
        b = BSpline(knots, out.control_points[i], 5)
        np.testing.assert_allclose(b(s.via_times), via, atol=1e-9 * max(1.0, pscale))


@FAST
@given(
    spline_cases(with_boundary=True, n_max=60), st.integers(1, 3), st.randoms(use_true_random=False)
)
def test_compiled_batch_equals_the_definition_evaluated_with_numpy(case, m, rnd):
    """build_batch's compiled loop (banded elimination) against the one definition, build,
    evaluated through the numpy backend (LAPACK's dense LU): the same to rounding."""
    via, h, mode, bc = case
    rng = np.random.default_rng(rnd.randrange(2**32))
    H = np.vstack([h, rng.uniform(0.05, 5.0, size=(m - 1, h.size))])
    boundary = bc.as_array(via.shape[1])
    got = build_batch(H, via, boundary, mode)
    ref = build(NumpyBatch(m), H, via, boundary, mode)
    coeffs = np.stack(ref.coeffs, axis=2)
    for name, a, b in (
        ("coeffs", got.coeffs, coeffs),
        ("control points", got.control_points, ref.control_points),
        ("jerk rms", got.jerk_rms, ref.jerk_rms),
    ):
        scale = np.abs(b).max(axis=tuple(range(1, b.ndim)), keepdims=True) + 1e-300
        np.testing.assert_allclose(a / scale, b / scale, rtol=0, atol=1e-11, err_msg=name)
    np.testing.assert_array_equal(got.knots, ref.knots)
    np.testing.assert_array_equal(got.intervals, ref.intervals)
    np.testing.assert_array_equal(got.duration, ref.duration[:, 0])


def test_dense_path_equals_scipy_interpolation():
    """Eighty via-points: the banded elimination over a long system against scipy's own solve
    of the same interpolation problem."""
    rng = np.random.default_rng(3)
    via = np.cumsum(rng.uniform(-0.2, 0.2, size=(80, 2)), axis=0)
    h = rng.choice([0.05, 0.3, 5.0], size=81)
    s = ViaPointSpline(via, h)
    knots = np.concatenate([np.zeros(6), s.times[1:-1], np.full(6, s.duration)])
    zero = [(order, np.zeros(2)) for order in (1, 2, 3)]
    ref = make_interp_spline(s.via_times, via, k=5, t=knots, bc_type=(zero, zero))
    np.testing.assert_allclose(s.control_points, ref.c, rtol=0, atol=1e-9 * np.abs(ref.c).max())
    np.testing.assert_allclose(s(s.via_times), via, atol=1e-9)


def test_build_batch_names_what_it_takes():
    with pytest.raises(InvalidInput, match=r"intervals \(m, 5\)"):
        build_batch(np.ones((2, 4)), paper.via(), np.zeros((2, 3, 6)), "free")
