"""The critical points and extreme values of quintic spans, one compiled loop over all of them.

On a span a trajectory is a quintic in its local coordinate ``x`` in ``[0, 1]``, so each
derivative takes its extreme values at a span end or at a real root of the next derivative. One
cascade finds those roots without a general polynomial solver: the snap (linear) and the jerk
(quadratic) in closed form; the jerk roots cut ``[0, 1]`` into pieces on which the acceleration
is monotone, so each piece holds at most one acceleration root, found by bracketed Newton; the
acceleration roots in turn cut the pieces on which the velocity is monotone.

Any point of ``[0, 1]`` is a valid place to evaluate, so a missing root is replaced by the left
end of its piece: the maximum over the candidate points can never exceed the true maximum, and it
equals it once every real critical point is among them.

Compiled with numba because the cascade is scalar, branchy work (a bracket, a Newton step and a
stop test per root): written with numpy over a swarm's ``m x S x dof`` spans it ran at a few
microseconds per array operation on a few thousand entries, and the limit check of a batch of
100 paper-benchmark candidates took 6.6 ms; with this loop it takes 1.7 ms, every span searched.
Batched companion-matrix eigenvalues (``numpy.linalg.eigvals``) were slower still.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .._compiled import kernel_array

MAX_NEWTON_STEPS = 40
STEP_TOL = 1e-12  # in x: a simple stationary point is then found to ~1e-24 in value
VALUE_TOL = 1e-15  # |f * step| relative to the largest |coefficient|
# The roots written per span (:func:`extreme_values`'s ``points``), by the derivative whose
# extremes they locate: the position's 4 (roots of the velocity), the velocity's 3 (of the
# acceleration), the acceleration's 2 (of the jerk) and the jerk's 1 (of the snap).
ROOT_SLOTS = ((0, 4), (4, 7), (7, 9), (9, 10))


@njit(cache=True)
def _horner(c: np.ndarray, degree: int, x: float) -> float:
    """``sum_r c[r] x**r`` for ``r <= degree``."""
    out = c[degree]
    for i in range(degree - 1, -1, -1):
        out = out * x + c[i]
    return out


@njit(cache=True)
def _root(c: np.ndarray, dc: np.ndarray, degree: int, a: float, b: float) -> float:
    """The root of ``c`` (degree ``degree``, derivative ``dc``) on ``[a, b]``, where it is
    monotone; ``a`` where the piece holds no sign change."""
    fa = _horner(c, degree, a)
    fb = _horner(c, degree, b)
    if not fa * fb <= 0.0:  # no sign change (or not a number): the left end
        return a
    rising = fb >= fa
    # Regula falsi start, then Newton steps kept inside the shrinking bracket (bisection fallback).
    denom = fb - fa
    x = a - fa * (b - a) / denom if denom != 0.0 else a
    x = min(max(x, a), b)
    scale = 0.0
    for i in range(degree + 1):
        scale = max(scale, abs(c[i]))
    tol = VALUE_TOL * scale
    last_step = 0.0
    for _ in range(MAX_NEWTON_STEPS):
        fx = _horner(c, degree, x)
        if (fx < 0.0) == rising:  # the root lies to the right of x
            a = x
        else:
            b = x
        dfx = _horner(dc, degree - 1, x)
        step = fx / dfx if dfx != 0.0 else 0.0
        # Plain Newton slows to a constant ratio r = 1 - 1/k at a root of multiplicity k (the
        # zero end conditions make double and triple roots common): scale the step by k.
        ratio = step / last_step if last_step != 0.0 else 0.0
        k = np.rint(1.0 / (1.0 - ratio)) if 0.3 < ratio < 0.8 else 1.0
        last_step = step
        newton = x - k * step
        # Rounding can put a converged step a hair outside the bracket: allow it, then clip.
        ok = newton >= a - STEP_TOL and newton <= b + STEP_TOL and dfx != 0.0
        small = abs(step) <= STEP_TOL or abs(fx * step) <= tol
        # The stop keeps the point the test was made at: near a multiple root f and f' are both
        # rounding noise, and the step they give can be large and meaningless. Stopping once
        # |f(x) step| is negligible bounds the error of the value whose stationary point this is.
        if (ok and small) or fx == 0.0 or b - a <= STEP_TOL:
            return x
        x = min(max(newton, a), b) if ok else 0.5 * (a + b)
    return x


@njit(cache=True)
def _in_unit(x: float) -> float:
    """``x`` where it lies in ``[0, 1]`` (so not NaN), else ``0``."""
    return x if 0.0 <= x <= 1.0 else 0.0


@njit(cache=True)
def _extremes(c: np.ndarray, degree: int, roots: np.ndarray, first: int, stop: int):
    """Max and min of ``c`` over the span ends and ``roots[first:stop]``."""
    at_0, at_1 = _horner(c, degree, 0.0), _horner(c, degree, 1.0)
    hi, lo = max(at_0, at_1), min(at_0, at_1)
    for r in range(first, stop):
        v = _horner(c, degree, roots[r])
        hi = max(hi, v)
        lo = min(lo, v)
    return hi, lo


@njit(cache=True)
def extreme_values(
    coeffs: np.ndarray,
    spans: np.ndarray,
    high: np.ndarray,
    low: np.ndarray,
    bound: np.ndarray,
    points: np.ndarray,
    with_points: bool,
    value_error: float,
) -> None:
    """Exact max and min of position, velocity, acceleration and jerk over all spans.

    ``coeffs (m, S, 6, dof)`` are the local Taylor coefficients in ``x``, ``spans (m, S)`` the span
    lengths (s). The outputs come filled with ``-inf``, ``inf`` and ``0`` and are widened over
    the spans. Writes ``high`` and ``low`` ``(m, 4, dof)``: orders 0..3 in SI units, the
    ``r``-th time derivative being ``spans**-r`` times the ``x``-derivative. Writes ``bound``
    ``(m, 4, dof)``: the largest over spans of the peak modulus raised by its proven error,
    ``value_error`` times the sum of the moduli of its polynomial's coefficients
    (:data:`hybridplan.trajectory.limits.VALUE_ERROR`). If ``with_points``, writes the roots in
    ``x`` to ``points (m, S, dof, 10)`` (:data:`ROOT_SLOTS`). A non-finite coefficient makes its
    joint's values NaN.
    """
    m, n_spans, _, dof = coeffs.shape
    # Row r: the coefficients in x of derivative r (position, velocity, acceleration, jerk).
    polys = np.zeros((4, 6))
    c, d1, d2, d3 = polys[0], polys[1], polys[2], polys[3]
    roots = np.empty(10)
    for i in range(m):
        for s in range(n_spans):
            inv_h = 1.0 / spans[i, s]
            for j in range(dof):
                if np.isnan(high[i, 0, j]):  # an earlier span was not finite
                    continue
                finite = True
                for r in range(6):
                    c[r] = coeffs[i, s, r, j]
                    finite = finite and np.isfinite(c[r])
                if not finite:
                    for order in range(4):
                        high[i, order, j] = low[i, order, j] = bound[i, order, j] = np.nan
                    continue
                # Each coefficient times its exact falling factorial: one rounding apiece.
                for r in range(5):
                    d1[r] = (r + 1) * c[r + 1]
                for r in range(4):
                    d2[r] = ((r + 1) * (r + 2)) * c[r + 2]
                for r in range(3):
                    d3[r] = ((r + 1) * (r + 2) * (r + 3)) * c[r + 3]
                # Snap 24 c4 + 120 c5 x: the jerk's stationary point.
                roots[9] = _in_unit(-d3[1] / (2.0 * d3[2])) if d3[2] != 0.0 else 0.0
                # Jerk roots, the cancellation-free quadratic formula. A negative discriminant
                # is clamped to 0, which yields the vertex: a harmless extra point for complex
                # roots, and the double root when rounding pushed it below zero.
                q0, q1, q2 = d3[0], d3[1], d3[2]
                if q2 == 0.0:  # a line
                    r1 = _in_unit(-q0 / q1) if q1 != 0.0 else 0.0
                    r2 = r1
                else:
                    disc = max(q1 * q1 - 4.0 * q2 * q0, 0.0)
                    q = -0.5 * (q1 + np.copysign(np.sqrt(disc), q1))
                    r1 = _in_unit(q / q2)
                    r2 = _in_unit(q0 / q) if q != 0.0 else 0.0
                    if r1 > r2:
                        r1, r2 = r2, r1
                roots[7], roots[8] = r1, r2
                # Acceleration roots on the pieces cut by the jerk roots, then velocity roots
                # on the pieces cut by those (each list is sorted, so are the pieces).
                roots[4] = _root(d2, d3, 3, 0.0, r1)
                roots[5] = _root(d2, d3, 3, r1, r2)
                roots[6] = _root(d2, d3, 3, r2, 1.0)
                roots[0] = _root(d1, d2, 4, 0.0, roots[4])
                roots[1] = _root(d1, d2, 4, roots[4], roots[5])
                roots[2] = _root(d1, d2, 4, roots[5], roots[6])
                roots[3] = _root(d1, d2, 4, roots[6], 1.0)
                if with_points:
                    for r in range(10):
                        points[i, s, j, r] = roots[r]
                scale = 1.0
                for order in range(4):
                    poly = polys[order]
                    first, stop = ROOT_SLOTS[order]
                    hi, lo = _extremes(poly, 5 - order, roots, first, stop)
                    hi *= scale
                    lo *= scale
                    size = 0.0  # the sum of |coefficients| the error bound is relative to
                    for r in range(6 - order):
                        size += abs(poly[r])
                    peak = max(abs(hi), abs(lo)) + value_error * size * scale
                    high[i, order, j] = max(high[i, order, j], hi)
                    low[i, order, j] = min(low[i, order, j], lo)
                    bound[i, order, j] = max(bound[i, order, j], peak)
                    scale *= inv_h


@dataclass(frozen=True)
class Ranges:
    """What :func:`ranges` finds for ``m`` candidates of ``S`` spans and ``dof`` joints.

    ``high``/``low`` ``(m, 4, dof)``: the exact max and min of position, velocity, acceleration
    and jerk. ``bound`` ``(m, 4, dof)``: no peak modulus exceeds it, rounding included.
    ``points`` ``(m, S, dof, 10)``: the roots in ``x`` (:data:`ROOT_SLOTS`), or empty.
    """

    high: np.ndarray
    low: np.ndarray
    bound: np.ndarray
    points: np.ndarray


def ranges(
    coeffs: np.ndarray, spans: np.ndarray, value_error: float, points: bool = False
) -> Ranges:
    """:func:`extreme_values` of ``coeffs (m, S, 6, dof)`` and ``spans (m, S)``, with its outputs
    allocated; the roots too when ``points``. ``value_error`` is an argument, not a global the
    compiled loop would freeze in its cache."""
    coeffs, spans = (kernel_array(v) for v in (coeffs, spans))
    m, n_spans, _, dof = coeffs.shape
    high, low, bound = (np.full((m, 4, dof), v) for v in (-np.inf, np.inf, 0.0))
    roots = np.empty((m, n_spans, dof, 10) if points else (0, 0, 0, 10))
    extreme_values(coeffs, spans, high, low, bound, roots, points, value_error)
    return Ranges(high, low, bound, roots)
