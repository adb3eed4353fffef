"""Tests of hybridplan.limits: exact extrema against dense sampling, companion-matrix roots and
hand-worked polynomials; the limit check against extrema(); TrajectoryProblem against both.

The references are independent of the code under test: scipy's BSpline evaluated on 10^4 points
per span (with an allowance derived from the sampling step), numpy's polynomial root finder, and
polynomials whose extrema are worked out by hand.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import BENCH_H
from strategies import interval as _interval
from strategies import value as _value

import hybridplan as hp
from hybridplan import paper
from hybridplan.config import BoundaryConditions, Limits
from hybridplan.optimize.problem import TrajectoryProblem
from hybridplan.trajectory.limits import VALUE_ERROR, Extrema, extrema, limit_check
from hybridplan.trajectory.spline import ViaPointSpline, build_batch

BENCH_VIA = paper.via()
BENCH_LIMITS = paper.limits()
SAMPLES_PER_SPAN = 10_000

FAST = settings(max_examples=25, deadline=None)


# ----------------------------------------------------------------------------------------------
# strategies and independent references
# ----------------------------------------------------------------------------------------------


@st.composite
def spline_cases(draw, with_boundary: bool = True):
    """``(via (n, dof), h (n_h,), mode, BoundaryConditions)``, n in 2..7, dof in 1..3."""
    n = draw(st.integers(2, 7))
    dof = draw(st.integers(1, 3))
    mode = draw(st.sampled_from(["free", "midpoint"]))
    via = np.array(draw(st.lists(_value, min_size=n * dof, max_size=n * dof))).reshape(n, dof)
    n_h = n + 1 if mode == "free" else n - 1
    h = np.array(draw(st.lists(_interval, min_size=n_h, max_size=n_h)))
    bc = BoundaryConditions()
    if with_boundary and draw(st.booleans()):
        vals = np.array(draw(st.lists(_value, min_size=6 * dof, max_size=6 * dof))).reshape(6, dof)
        bc = BoundaryConditions(*vals)
    return via, h, mode, bc


def exact_of(spline: ViaPointSpline) -> Extrema:
    """extrema() of one spline, from its own coefficients."""
    return extrema(spline.coeffs[None], spline.intervals[None])


def dense_reference(spline: ViaPointSpline, k: int = SAMPLES_PER_SPAN):
    """scipy's BSpline sampled on ``k`` points per knot span.

    Returns ``(maximum, minimum, allowance)``, each ``(4, dof)`` for orders 0..3. The allowance
    bounds what sampling can miss: on a span the maximum is either a sampled span end or a
    stationary point ``x*`` (``f'(x*) = 0``) within ``delta / 2`` of a sample, so it exceeds that
    sample by at most ``sup|f''| (delta / 2)**2 / 2``. ``sup|f''|`` (derivative ``r + 2 <= 5``)
    is itself sampled, with a 10 % margin for what that sampling misses.
    """
    b = spline.to_bspline()
    dof = spline.dof
    maximum = np.full((4, dof), -np.inf)
    minimum = np.full((4, dof), np.inf)
    allowance = np.zeros((4, dof))
    edges = b.t[5:-5]  # 0, every interior knot, T: the span ends as scipy sees them
    for a, c in zip(edges[:-1], edges[1:], strict=True):
        t = np.linspace(a, c, k)
        t[-1] = c
        delta = (c - a) / (k - 1)
        values = [b(t, r) for r in range(6)]
        for r in range(4):
            maximum[r] = np.maximum(maximum[r], values[r].max(axis=0))
            minimum[r] = np.minimum(minimum[r], values[r].min(axis=0))
            # Without the right end: derivative 5 jumps there and scipy takes the next span's.
            curvature = 1.1 * np.abs(values[r + 2][:-1]).max(axis=0)
            allowance[r] = np.maximum(allowance[r], 0.125 * curvature * delta**2)
    return maximum, minimum, allowance


def rounding_floor(spline: ViaPointSpline, reference: np.ndarray) -> np.ndarray:
    """Rounding allowance ``(4, 1)`` between scipy's de Boor values and the Taylor form.

    The Taylor coefficients carry an absolute error of order ``eps * max|ctrl|`` in local units,
    divided by ``h**r`` for a time derivative; the rest is relative to the values themselves.
    """
    ctrl = np.abs(spline.control_points).max()
    h_min = spline.intervals.min()
    out = np.empty((4, 1))
    for r in range(4):
        scale = np.abs(reference[r]).max()
        out[r] = 1e-12 * (scale + ctrl / h_min**r) + 1e-300
    return out


def roots_reference(spline: ViaPointSpline) -> tuple[np.ndarray, np.ndarray]:
    """Extrema ``(4, dof)`` from ``numpy.roots`` (companion-matrix eigenvalues) per span.

    Candidates are the span ends and every root of the next derivative whose real part lies in
    [0, 1] and whose imaginary part is small (multiple roots come back as near-real clusters).
    Spurious candidates cannot raise a maximum: they are still points of the span.
    """
    dof = spline.dof
    maximum = np.full((4, dof), -np.inf)
    minimum = np.full((4, dof), np.inf)
    for span in range(spline.coeffs.shape[0]):
        h = spline.intervals[span]
        for j in range(dof):
            poly = np.polynomial.Polynomial(spline.coeffs[span, :, j])
            for r in range(4):
                f = poly.deriv(r) if r else poly
                df = f.deriv()
                candidates = [0.0, 1.0]
                if df.degree() >= 1 and np.any(df.coef != 0):
                    z = df.roots()
                    z = z[(np.abs(z.imag) <= 1e-4) & (z.real >= -1e-9) & (z.real <= 1 + 1e-9)]
                    candidates += list(np.clip(z.real, 0.0, 1.0))
                values = f(np.array(candidates)) / h**r
                maximum[r, j] = max(maximum[r, j], values.max())
                minimum[r, j] = min(minimum[r, j], values.min())
    return maximum, minimum


def _check_against_dense(spline: ViaPointSpline) -> None:
    ex = exact_of(spline)
    s_max, s_min, allowance = dense_reference(spline)
    floor = rounding_floor(spline, np.maximum(np.abs(s_max), np.abs(s_min)))
    e_max, e_min = ex.maximum[0], ex.minimum[0]
    for r in range(4):
        msg = f"order {r}"
        # Sampling can only miss a peak: the exact value is at least the sampled one ...
        assert np.all(e_max[r] >= s_max[r] - floor[r]), msg
        assert np.all(e_min[r] <= s_min[r] + floor[r]), msg
        # ... and at most what the step can hide.
        assert np.all(e_max[r] <= s_max[r] + allowance[r] + floor[r]), msg
        assert np.all(e_min[r] >= s_min[r] - allowance[r] - floor[r]), msg


# ----------------------------------------------------------------------------------------------
# extrema against dense sampling and against companion-matrix roots
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "h, mode",
    [(BENCH_H, "free"), (np.array([2.5, 3.0, 2.0]), "midpoint"), (np.full(5, 0.05), "free")],
)
def test_benchmark_extrema_against_dense_sampling(h, mode):
    spline = ViaPointSpline(BENCH_VIA, h, mode)
    _check_against_dense(spline)
    # Zero end conditions: velocity, acceleration and jerk start and end at zero, so the
    # velocity range contains 0 (a triple root at each end) and so do the others.
    ex = exact_of(spline)
    assert np.all(ex.maximum[0, 1:] >= -1e-9) and np.all(ex.minimum[0, 1:] <= 1e-9)
    # Position passes through every via-point, so its range contains them.
    assert np.all(ex.maximum[0, 0] >= BENCH_VIA.max(axis=0) - 1e-12)
    assert np.all(ex.minimum[0, 0] <= BENCH_VIA.min(axis=0) + 1e-12)


@FAST
@given(spline_cases())
def test_extrema_against_dense_sampling(case):
    via, h, mode, bc = case
    _check_against_dense(ViaPointSpline(via, h, mode, bc))


@FAST
@given(spline_cases())
def test_extrema_against_numpy_roots(case):
    via, h, mode, bc = case
    spline = ViaPointSpline(via, h, mode, bc)
    ex = exact_of(spline)
    r_max, r_min = roots_reference(spline)
    for r in range(4):
        scale = max(np.abs(r_max[r]).max(), np.abs(r_min[r]).max())
        # Both evaluate the same Taylor form; only root accuracy and rounding differ.
        tol = 1e-10 * scale + 1e-300
        np.testing.assert_allclose(ex.maximum[0, r], r_max[r], rtol=0, atol=tol, err_msg=f"{r}")
        np.testing.assert_allclose(ex.minimum[0, r], r_min[r], rtol=0, atol=tol, err_msg=f"{r}")


def test_extrema_shapes_and_batch_rows_are_independent():
    rng = np.random.default_rng(3)
    H = rng.uniform(0.05, 5.0, size=(7, 5))
    built = build_batch(H, BENCH_VIA, np.zeros((2, 3, 6)), "free")
    ex = extrema(built.coeffs, built.intervals)
    assert ex.maximum.shape == ex.minimum.shape == ex.peak.shape == (7, 4, 6)
    assert np.all(ex.maximum >= ex.minimum)
    np.testing.assert_array_equal(ex.peak, np.maximum(np.abs(ex.maximum), np.abs(ex.minimum)))
    for i in range(7):
        one = extrema(built.coeffs[i : i + 1], built.intervals[i : i + 1])
        np.testing.assert_allclose(one.maximum[0], ex.maximum[i], rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(one.minimum[0], ex.minimum[i], rtol=1e-14, atol=1e-14)


def test_a_non_finite_coefficient_makes_only_its_joint_not_a_number():
    """Overflowed coefficients must not pass for small extrema: the joint's values are NaN, and
    the other joints and candidates are unchanged."""
    rng = np.random.default_rng(4)
    built = build_batch(rng.uniform(0.05, 5.0, size=(3, 5)), BENCH_VIA, np.zeros((2, 3, 6)), "free")
    clean = extrema(built.coeffs, built.intervals)
    for bad in (np.inf, -np.inf, np.nan):
        coeffs = built.coeffs.copy()
        coeffs[1, 2, 4, 3] = bad  # candidate 1, span 2, x**4, joint 3
        ex = extrema(coeffs, built.intervals)
        assert np.all(np.isnan(ex.maximum[1, :, 3])) and np.all(np.isnan(ex.minimum[1, :, 3]))
        keep = np.ones(ex.maximum.shape, bool)
        keep[1, :, 3] = False
        np.testing.assert_array_equal(ex.maximum[keep], clean.maximum[keep])
        np.testing.assert_array_equal(ex.minimum[keep], clean.minimum[keep])


# ----------------------------------------------------------------------------------------------
# hand-worked polynomials
# ----------------------------------------------------------------------------------------------


def _with_rth_derivative(g: np.ndarray, r: int, h: float) -> np.ndarray:
    """Taylor coefficients (6,) of a quintic in x whose r-th *time* derivative is ``g(x)``.

    ``d^r f / dt^r = h**-r d^r f / dx^r``, so ``f`` is the r-fold x-antiderivative of
    ``h**r g`` (zero constants): coefficient ``k + r`` is ``h**r g_k k! / (k + r)!``.
    """
    out = np.zeros(6)
    for k, gk in enumerate(g):
        out[k + r] = h**r * gk * math.factorial(k) / math.factorial(k + r)
    return out


def test_peak_between_coarse_samples_is_found():
    """g(x) = 1 - (x - 0.35)^2 as position, velocity, acceleration and jerk (one joint each).

    By hand: max g = 1 at x = 0.35, min g = g(1) = 1 - 0.65^2 = 0.5775. A grid of step 0.1 sees
    at best g(0.3) = g(0.4) = 0.9975.
    """
    x0, h = 0.35, 2.0
    g = np.array([1.0 - x0**2, 2.0 * x0, -1.0])  # 1 - (x - x0)^2, ascending
    coeffs = np.stack([_with_rth_derivative(g, r, h) for r in range(4)], axis=-1)  # (6, 4)
    ex = extrema(coeffs[None, None], np.array([[h]]))
    coarse = np.linspace(0.0, 1.0, 11)
    for r in range(4):
        poly = np.polynomial.Polynomial(coeffs[:, r])
        sampled = (poly.deriv(r) if r else poly)(coarse) / h**r
        assert sampled.max() == pytest.approx(0.9975, abs=1e-12)  # coarse sampling: too low
        assert ex.maximum[0, r, r] == pytest.approx(1.0, abs=1e-13)
        assert ex.minimum[0, r, r] == pytest.approx(1.0 - 0.65**2, abs=1e-13)


def test_rest_to_rest_quintic_with_double_roots():
    """q(x) = 10x^3 - 15x^4 + 6x^5 on a span of h seconds, worked by hand.

    v = 30 x^2 (1 - x)^2 / h: double roots at both ends, max 30/16 at x = 1/2.
    a = 60 x (1 - x)(1 - 2x) / h^2: extremes +-10/sqrt(3) at x = 1/2 -+ sqrt(3)/6.
    j = (60 - 360 x + 360 x^2) / h^3: 60 at both ends, -30 at x = 1/2.
    """
    for h in (0.05, 1.0, 3.0):
        coeffs = np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])[None, None, :, None]
        ex = extrema(coeffs, np.array([[h]]))
        want_max = [1.0, 1.875 / h, 10.0 / math.sqrt(3.0) / h**2, 60.0 / h**3]
        want_min = [0.0, 0.0, -10.0 / math.sqrt(3.0) / h**2, -30.0 / h**3]
        np.testing.assert_allclose(ex.maximum[0, :, 0], want_max, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(ex.minimum[0, :, 0], want_min, rtol=1e-13, atol=1e-14)


def test_triple_root_of_the_velocity_inside_a_span():
    """q(x) = 2 + (x - x0)^4: velocity 4(x - x0)^3 (triple root), acceleration 12(x - x0)^2
    (double root), jerk 24(x - x0); min position 2 at x0, by hand."""
    x0 = 0.37
    poly = np.polynomial.Polynomial([-x0, 1.0]) ** 4 + 2.0
    coeffs = np.zeros(6)
    coeffs[:5] = poly.coef
    ex = extrema(coeffs[None, None, :, None], np.array([[1.0]]))
    assert ex.minimum[0, 0, 0] == pytest.approx(2.0, abs=1e-13)
    assert ex.maximum[0, 0, 0] == pytest.approx(2.0 + (1 - x0) ** 4, rel=1e-13)
    assert ex.minimum[0, 1, 0] == pytest.approx(-4 * x0**3, rel=1e-12)
    assert ex.maximum[0, 1, 0] == pytest.approx(4 * (1 - x0) ** 3, rel=1e-12)
    assert ex.minimum[0, 2, 0] == pytest.approx(0.0, abs=1e-12)
    assert ex.maximum[0, 2, 0] == pytest.approx(12 * (1 - x0) ** 2, rel=1e-12)
    assert ex.minimum[0, 3, 0] == pytest.approx(-24 * x0, rel=1e-12)


def test_constant_and_linear_spans():
    coeffs = np.zeros((1, 2, 6, 2))
    coeffs[0, :, 0, 0] = 0.5  # joint 0 constant
    coeffs[0, 0, :2, 1] = [1.0, -2.0]  # joint 1: 1 - 2x on span 0 (h=0.5), then constant -1
    coeffs[0, 1, 0, 1] = -1.0
    ex = extrema(coeffs, np.array([[0.5, 2.0]]))
    np.testing.assert_allclose(ex.maximum[0, :, 0], [0.5, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(ex.minimum[0, :, 0], [0.5, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(ex.maximum[0, :, 1], [1.0, 0.0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(ex.minimum[0, :, 1], [-1.0, -4.0, 0, 0], atol=1e-15)


@st.composite
def prescribed_critical_points(draw):
    """Per order r = 0..3, a quintic whose derivative r + 1 is ``s * prod(x - z_i)``.

    The ``4 - r`` roots ``z_i`` are drawn in [-0.2, 1.2], often twice (double roots), so the
    critical points of derivative r are known exactly. Triple roots are left to
    :func:`test_velocity_peak_at_a_triple_root_of_the_acceleration` (a known failure).
    """
    h = draw(st.sampled_from([0.05, 0.5, 1.0, 5.0]))
    polys, roots = [], []
    for r in range(4):
        pool = draw(st.lists(st.floats(-0.2, 1.2), min_size=1, max_size=4 - r))
        z = draw(st.lists(st.sampled_from(pool), min_size=4 - r, max_size=4 - r))
        z = [v for i, v in enumerate(z) if z[:i].count(v) < 2]  # at most double
        z += [-0.5 - 0.1 * i for i in range(4 - r - len(z))]  # simple roots outside [0, 1]
        s = draw(st.sampled_from([-3.0, -1.0, 0.5, 2.0]))
        d = np.polynomial.Polynomial.fromroots(z) * s  # derivative r + 1 in x, degree 4 - r
        f = d.integ(r + 1, k=[draw(st.floats(-1.0, 1.0))] * (r + 1))
        polys.append(f)
        roots.append(np.array(z))
    return h, polys, roots


@FAST
@given(prescribed_critical_points())
def test_extrema_with_prescribed_multiple_critical_points(case):
    h, polys, roots = case
    coeffs = np.zeros((6, 4))
    for j, f in enumerate(polys):
        coeffs[: f.coef.size, j] = f.coef
    ex = extrema(coeffs[None, None], np.array([[h]]))
    for r, (f, z) in enumerate(zip(polys, roots, strict=True)):
        g = f.deriv(r) if r else f  # derivative r, in x
        candidates = np.concatenate([[0.0, 1.0], z[(z >= 0.0) & (z <= 1.0)]])
        values = g(candidates) / h**r
        scale = np.abs(g.coef).sum() / h**r
        assert ex.maximum[0, r, r] == pytest.approx(values.max(), abs=1e-12 * scale)
        assert ex.minimum[0, r, r] == pytest.approx(values.min(), abs=1e-12 * scale)


@pytest.mark.parametrize("z, s", [(0.08, -1.0), (0.83108493, -0.5), (0.08, 2.0)])
def test_velocity_peak_at_a_triple_root_of_the_acceleration(z, s):
    """q'' = s (x - z)^3, q'(0) = 0 on a 1 s span: q' = s ((x - z)^4 - z^4) / 4.

    By hand the velocity's extreme values are 0 at x = 0, -s z^4 / 4 at x = z and
    s ((1 - z)^4 - z^4) / 4 at x = 1.
    """
    acc = np.polynomial.Polynomial.fromroots([z, z, z]) * s
    q = acc.integ(2)
    coeffs = np.zeros(6)
    coeffs[: q.coef.size] = q.coef
    ex = extrema(coeffs[None, None, :, None], np.array([[1.0]]))
    ends = [0.0, -s * z**4 / 4, s * ((1 - z) ** 4 - z**4) / 4]
    # Dense sampling is a lower bound on any true maximum.
    x = np.linspace(0.0, 1.0, 100_001)
    sampled = q.deriv()(x)
    assert ex.maximum[0, 1, 0] >= sampled.max() - 1e-15
    assert ex.minimum[0, 1, 0] <= sampled.min() + 1e-15
    assert ex.maximum[0, 1, 0] == pytest.approx(max(ends), abs=1e-15)
    assert ex.minimum[0, 1, 0] == pytest.approx(min(ends), abs=1e-15)


# ----------------------------------------------------------------------------------------------
# the control-point hull is conservative
# ----------------------------------------------------------------------------------------------


def _hull(spline: ViaPointSpline) -> tuple[np.ndarray, np.ndarray]:
    """Max and min ``(4, dof)`` of the control points of the derivative B-splines (scipy)."""
    b = spline.to_bspline()
    highs, lows = [], []
    for r in range(4):
        c = b.derivative(r).c if r else b.c
        highs.append(c.max(axis=0))
        lows.append(c.min(axis=0))
    return np.array(highs), np.array(lows)


def test_control_point_hull_is_conservative_and_exact_is_tighter():
    spline = ViaPointSpline(BENCH_VIA, BENCH_H)
    ex = exact_of(spline)
    hi, lo = _hull(spline)
    tol = 1e-12 * np.maximum(np.abs(hi), np.abs(lo))
    assert np.all(hi >= ex.maximum[0] - tol)
    assert np.all(lo <= ex.minimum[0] + tol)
    # Strictly larger for the velocity, acceleration and jerk of every benchmark joint.
    peak_hull = np.maximum(np.abs(hi), np.abs(lo))
    assert np.all(peak_hull[1:] > ex.peak[0, 1:] * (1 + 1e-6))

    # Consequence: the hull rejects feasible trajectories. The exact and the hull-based
    # "smallest feasible time scale" (derivative r scales as c**-r) differ; a trajectory scaled
    # between them is feasible exactly but not according to the hull.
    limits = np.stack([BENCH_LIMITS.velocity, BENCH_LIMITS.acceleration, BENCH_LIMITS.jerk])
    orders = np.array([1.0, 2.0, 3.0])[:, None]
    c_exact = ((ex.peak[0, 1:] / limits) ** (1 / orders)).max()
    c_hull = ((peak_hull[1:] / limits) ** (1 / orders)).max()
    assert c_hull > c_exact * 1.01
    c = math.sqrt(c_exact * c_hull)
    problem = TrajectoryProblem(BENCH_VIA, BENCH_LIMITS, (0.01, 50.0))
    assert problem.evaluate((c * BENCH_H)[None]).violation[0] == 0.0
    scaled = ViaPointSpline(BENCH_VIA, c * BENCH_H)
    hi_c, lo_c = _hull(scaled)
    hull_peak = np.maximum(np.abs(hi_c), np.abs(lo_c))[1:]
    assert np.any(hull_peak > limits)


@FAST
@given(spline_cases())
def test_control_point_hull_contains_the_exact_range(case):
    via, h, mode, bc = case
    spline = ViaPointSpline(via, h, mode, bc)
    ex = exact_of(spline)
    hi, lo = _hull(spline)
    floor = rounding_floor(spline, np.maximum(np.abs(hi), np.abs(lo)))
    assert np.all(hi >= ex.maximum[0] - floor)
    assert np.all(lo <= ex.minimum[0] + floor)


# ----------------------------------------------------------------------------------------------
# limit_check against extrema()
# ----------------------------------------------------------------------------------------------


def _excess_from_extrema(ex: Extrema, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    return np.maximum(ex.maximum - upper, 0.0) + np.maximum(lower - ex.minimum, 0.0)


def _time_scale_from_extrema(ex: Extrema, upper: np.ndarray) -> np.ndarray:
    """max over r = 1..3 and joints of (peak_r / limit_r) ** (1/r); inf off the position band."""
    ratios = [(ex.peak[:, r] / upper[r]) ** (1.0 / r) for r in (1, 2, 3)]
    return np.max([q.max(axis=1) for q in ratios], axis=0)


@FAST
@given(
    spline_cases(),
    st.lists(st.floats(-0.5, 1.5), min_size=2, max_size=2),
    st.lists(st.floats(0.2, 1.5), min_size=3, max_size=3),
)
def test_limit_check_equals_the_excess_over_exact_extrema(case, pos_fracs, fracs):
    """Random bands, many of which cut through the range of the trajectory."""
    via, h, mode, bc = case
    spline = ViaPointSpline(via, h, mode, bc)
    coeffs, spans = spline.coeffs[None], spline.intervals[None]
    ex = extrema(coeffs, spans)
    lo_frac, hi_frac = sorted(pos_fracs)
    hi_frac = max(hi_frac, lo_frac + 0.05)
    p_min, p_max = ex.minimum[0, 0], ex.maximum[0, 0]
    width = p_max - p_min + 1e-3
    lower = np.empty((4, spline.dof))
    upper = np.empty((4, spline.dof))
    lower[0], upper[0] = p_min + lo_frac * width, p_min + hi_frac * width
    for r in (1, 2, 3):
        upper[r] = fracs[r - 1] * ex.peak[0, r] + 1e-3
        lower[r] = -upper[r]
    check = limit_check(coeffs, spans, lower, upper)
    want = _excess_from_extrema(ex, lower, upper)
    scale = np.maximum(np.abs(ex.maximum[0]), np.abs(ex.minimum[0])).max(axis=1, keepdims=True)
    assert check.excess.shape == (1, 4, spline.dof)
    assert np.all(check.excess >= 0.0)
    assert np.all(np.abs(check.excess[0] - want[0]) <= 1e-12 * scale + 1e-300)
    # The time scale is that of the exact peaks, and infinite once the position band is left.
    if np.any(want[0, 0] > 0):
        assert np.isinf(check.time_scale[0])
    else:
        assert check.time_scale[0] == pytest.approx(
            _time_scale_from_extrema(ex, upper)[0], rel=1e-12
        )


def test_limit_check_is_zero_for_generous_limits():
    rng = np.random.default_rng(5)
    H = rng.uniform(0.05, 5.0, size=(20, 5))
    built = build_batch(H, BENCH_VIA, np.zeros((2, 3, 6)), "free")
    ex = extrema(built.coeffs, built.intervals)
    big = 1.01 * ex.peak.max(axis=0) + 1e-9  # (4, dof) beyond every candidate
    check = limit_check(built.coeffs, built.intervals, -big, big)
    np.testing.assert_array_equal(check.excess, 0.0)
    assert np.all(check.time_scale < 1.0)
    # A band just inside one candidate's peak catches exactly the candidates reaching it.
    k = int(np.argmax(ex.peak[:, 1, 0]))
    tight = big.copy()
    tight[1, 0] = 0.999 * ex.peak[k, 1, 0]
    check = limit_check(built.coeffs, built.intervals, -tight, tight)
    hit = check.excess[:, 1, 0] > 0
    assert hit[k]
    np.testing.assert_array_equal(hit, ex.peak[:, 1, 0] > tight[1, 0])
    mask = np.ones((4, 6), bool)
    mask[1, 0] = False
    assert np.all(check.excess[:, mask] == 0.0)


# ----------------------------------------------------------------------------------------------
# TrajectoryProblem.evaluate
# ----------------------------------------------------------------------------------------------


def _within(ex: Extrema, problem: TrajectoryProblem) -> np.ndarray:
    ok = (ex.maximum <= problem.band_upper) & (ex.minimum >= problem.band_lower)
    return ok.all(axis=(1, 2))


@pytest.mark.parametrize("mode", ["free", "midpoint"])
def test_problem_violation_is_zero_iff_exact_extrema_are_within_limits(mode):
    problem = TrajectoryProblem(BENCH_VIA, BENCH_LIMITS, (0.05, 5.0), virtual_points=mode)
    rng = np.random.default_rng(11)
    X = rng.uniform(0.05, 5.0, size=(60, problem.n_var))
    X[:20] = rng.uniform(3.0, 5.0, size=(20, problem.n_var))  # slow ones: mostly feasible
    ev = problem.evaluate(X)

    assert ev.objectives.shape == (60, 2)
    assert ev.violation.shape == (60,)
    assert ev.excess.shape == (60, 4, 6)
    # Also right at the boundary: each candidate scaled just above / below its exact time scale.
    finite = np.isfinite(ev.time_scale)
    near = np.concatenate(
        [X[finite] * ev.time_scale[finite, None] * f for f in (1 + 1e-7, 1 - 1e-7)]
    )
    X_all = np.concatenate([X, near])
    ev_all, ex_all = problem.evaluate(X_all), problem.extrema(X_all)
    inside = _within(ex_all, problem)
    np.testing.assert_array_equal(ev_all.violation == 0.0, inside)
    np.testing.assert_array_equal(ev_all.feasible, inside)
    assert inside.any() and (~inside).any()
    # The scaled excess is the band excess of the exact extrema over the fixed half-widths.
    want = _excess_from_extrema(ex_all, problem.band_lower, problem.band_upper) / problem.band_scale
    np.testing.assert_allclose(ev_all.excess, want, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(ev_all.violation, want.sum(axis=(1, 2)), rtol=1e-12, atol=1e-14)
    # Objectives: duration and jerk objective of the single spline.
    for i in range(0, 60, 7):
        s = problem.spline(X[i])
        assert ev.objectives[i, 0] == pytest.approx(s.duration, rel=1e-14)
        assert ev.objectives[i, 1] == pytest.approx(s.jerk_objective, rel=1e-12)
        assert ev.objectives[i, 0] == pytest.approx(X[i].sum(), rel=1e-14)


def test_problem_limits_are_the_benchmark_limits_in_radians():
    problem = TrajectoryProblem(BENCH_VIA, BENCH_LIMITS)
    np.testing.assert_allclose(problem.band_upper[1], np.deg2rad([100, 95, 100, 150, 130, 110]))
    np.testing.assert_allclose(problem.band_lower[2], -np.deg2rad([60, 60, 75, 70, 90, 80]))
    np.testing.assert_allclose(problem.band_upper[3], np.deg2rad([60, 66, 85, 70, 75, 70]))
    np.testing.assert_allclose(problem.band_upper[0], np.full(6, np.pi))
    np.testing.assert_allclose(problem.band_lower[0], np.full(6, -np.pi))


@FAST
@given(spline_cases(), st.floats(0.3, 3.0), st.randoms(use_true_random=False))
def test_problem_matches_extrema_on_random_cases(case, frac, rnd):
    via, h, mode, bc = case
    dof = via.shape[1]
    spline = ViaPointSpline(via, h, mode, bc)
    ex = exact_of(spline)
    # Limits near the trajectory's own peaks, so both feasible and infeasible cases arise.
    rng = np.random.default_rng(rnd.randrange(2**32))
    peaks = ex.peak[0, 1:] * rng.uniform(0.5, 1.5, size=(3, dof)) * frac + 1e-3
    if bc is not None:  # the end conditions themselves must be within the limits (InvalidInput)
        peaks = np.maximum(peaks, np.abs(bc.as_array(dof)).max(axis=0))
    position = np.abs(via).max(axis=0) + 0.5
    limits = Limits(peaks[0], peaks[1], peaks[2], position)
    problem = TrajectoryProblem(via, limits, (0.05, 5.0), mode, bc)
    ev = problem.evaluate(h[None])
    pe = problem.extrema(h[None])
    np.testing.assert_array_equal(pe.maximum, ex.maximum)
    np.testing.assert_array_equal(pe.minimum, ex.minimum)
    assert (ev.violation[0] == 0.0) == bool(_within(ex, problem)[0])
    assert ev.objectives[0, 0] == pytest.approx(spline.duration, rel=1e-14)
    assert ev.objectives[0, 1] == pytest.approx(spline.jerk_objective, rel=1e-12, abs=1e-300)


def test_problem_rejects_bad_candidates():
    problem = TrajectoryProblem(BENCH_VIA, BENCH_LIMITS)
    with pytest.raises(hp.InvalidInput, match=r"\(any, 5\)"):
        problem.evaluate(np.ones((3, 4)))
    with pytest.raises(hp.InvalidInput, match="positive"):
        problem.evaluate(np.array([[1.0, 1.0, 0.0, 1.0, 1.0]]))


# --- the extrema's proven error, and members scaled right onto the limits -------------------


def _exact_span_peak(c, h: float, order: int) -> Fraction:
    """Largest modulus of derivative ``order`` of one span (local Taylor coefficients ``c``,
    length ``h``) in exact rational arithmetic: its stationary points bracketed through the
    derivatives' own roots and bisected to 2**-70 (the value then errs by far less than the
    bound under test)."""

    def value(p, x):
        out = Fraction(0)
        for ci in reversed(p):
            out = out * x + ci
        return out

    def derivative(p):
        return [p[i] * i for i in range(1, len(p))]

    def roots(p):
        if len(p) <= 1 or not any(p):
            return []
        cuts = [Fraction(0), *sorted(r for r in roots(derivative(p)) if 0 < r < 1), Fraction(1)]
        found = []
        for a, b in zip(cuts[:-1], cuts[1:]):
            fa, fb = value(p, a), value(p, b)
            if fa == 0 or fa * fb < 0:
                lo, hi = a, b
                while fa != 0 and hi - lo > Fraction(1, 2**70):
                    mid = (lo + hi) / 2
                    if (value(p, mid) > 0) == (fa > 0):
                        lo = mid
                    else:
                        hi = mid
                found.append(lo)
        return found

    p = [Fraction(float(v)) for v in c]
    for _ in range(order):
        p = derivative(p)
    p = [pi / Fraction(h) ** order for pi in p]
    points = [Fraction(0), Fraction(1), *roots(derivative(p))]
    return max(abs(value(p, x)) for x in points)


@settings(max_examples=5, deadline=None)
@given(st.lists(_interval, min_size=5, max_size=5))
def test_extreme_values_are_within_their_proven_error(h):
    """Every exact peak of every order and span, against rational arithmetic."""
    problem = TrajectoryProblem(paper.via(), paper.limits(), (0.05, 5.0))
    built = problem.build(np.array([h]))
    ex = extrema(built.coeffs, built.intervals)
    for order in range(4):
        for joint in range(6):
            exact = max(
                _exact_span_peak(built.coeffs[0, s, :, joint], built.intervals[0, s], order)
                for s in range(built.intervals.shape[1])
            )
            local = built.coeffs[0, :, :, joint]
            k = np.arange(order, 6)
            falling = np.prod([k - i for i in range(order)], axis=0) if order else 1.0
            scale = (np.abs(local[:, order:]) * falling).sum(axis=1) / built.intervals[0] ** order
            bound = VALUE_ERROR * scale.max()
            assert abs(float(Fraction(float(ex.peak[0, order, joint])) - exact)) <= bound


def _sampled_peak(spline: ViaPointSpline, order: int) -> np.ndarray:
    """Largest sampled modulus per joint: every span 2,000 times, then 2,000 times again over the
    sampling step either side of each joint's largest sample (scipy's BSpline, not our code)."""
    edges = np.concatenate([[0.0], np.cumsum(spline.intervals)])
    t = np.concatenate([np.linspace(a, b, 2000) for a, b in zip(edges[:-1], edges[1:])])
    values = np.abs(spline(t, order))
    peaks = values.max(axis=0)
    step = np.diff(t).max()
    for j, i in enumerate(values.argmax(axis=0)):
        near = np.clip(np.linspace(t[i] - step, t[i] + step, 2000), 0.0, spline.duration)
        peaks[j] = max(peaks[j], np.abs(spline(near, order)[:, j]).max())
    return peaks


@settings(max_examples=25, deadline=None)
@given(st.lists(_interval, min_size=5, max_size=5))
def test_time_scaled_copies_sit_on_the_limits_and_never_beyond(h):
    limits = paper.limits()
    problem = TrajectoryProblem(paper.via(), limits, (1e-3, 50.0))
    X = np.array([h])
    X_copy, _, _ = problem.time_scaled_copies(X, problem.evaluate(X))
    if not X_copy.shape[0]:
        return  # outside the interval bounds once scaled
    spline = ViaPointSpline(paper.via(), X_copy[0])
    ratios = [
        _sampled_peak(spline, order) / limit
        for order, limit in ((1, limits.velocity), (2, limits.acceleration), (3, limits.jerk))
    ]
    worst = max(r.max() for r in ratios)
    assert worst <= 1.0  # never beyond a limit, not by any tolerance
    assert worst >= 1.0 - 1e-6  # and right on one: the copy is as fast as the limits allow
