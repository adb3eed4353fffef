"""Exact extrema of position, velocity, acceleration and jerk, vectorised over candidates.

On every knot span each derivative is a polynomial in the local coordinate ``x`` in ``[0, 1]``,
so its extreme values lie at a span end or at a real root of the next derivative. One cascade per
span quintic finds those roots without a general polynomial solver: the snap (linear) and the jerk
(quadratic) are solved in closed form; the jerk roots cut ``[0, 1]`` into pieces on which the
acceleration is monotone, so each piece holds at most one acceleration root, found by bracketed
Newton; the acceleration roots in turn cut the pieces on which the velocity is monotone. Batched
companion-matrix eigenvalues (``numpy.linalg.eigvals``) were measured several times slower for a
swarm of 100 candidates, hence this hand-written kernel.

Any point of ``[0, 1]`` is a valid place to evaluate, so a missing root is replaced by the left end
of its piece: the maximum over the candidate points can never exceed the true maximum, and it
equals it once every real critical point is among them. Not sampled (sampling misses peaks) and
not the control-point hull (conservative: it forbids feasible fast trajectories). The hull is used
only to skip spans that provably cannot hold the extreme value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .polynomial import bernstein_matrix, derivative_coeffs, horner

_MAX_NEWTON_STEPS = 40
_STEP_TOL = 1e-12  # in x: a simple stationary point is then found to ~1e-24 in value
_VALUE_TOL = 1e-15  # |f * step| relative to the coefficient scale


def _max_last(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=-1)`` for a short last axis (numpy's reduction is slow there)."""
    out = a[..., 0]
    for i in range(1, a.shape[-1]):
        out = np.maximum(out, a[..., i])
    return out


def _min_last(a: np.ndarray) -> np.ndarray:
    """``a.min(axis=-1)`` for a short last axis."""
    out = a[..., 0]
    for i in range(1, a.shape[-1]):
        out = np.minimum(out, a[..., i])
    return out


def _roots_on_pieces(coeffs: np.ndarray, breaks: np.ndarray) -> np.ndarray:
    """Root of ``coeffs (k, d+1)`` on each piece of ``[0, 1]`` cut at the sorted ``breaks (k, K)``.

    The polynomial must be monotone on every piece (``breaks`` include every root of its
    derivative). Returns ``(k, K + 1)`` points, each the root of its piece or, where the piece
    has no sign change, its left end.
    """
    lo = np.concatenate([np.zeros((breaks.shape[0], 1)), breaks], axis=-1)
    hi = np.concatenate([breaks, np.ones((breaks.shape[0], 1))], axis=-1)
    f_lo = horner(coeffs, lo)
    f_hi = horner(coeffs, hi)
    out = lo.copy()
    rows, piece = np.nonzero(f_lo * f_hi <= 0.0)
    if rows.size == 0:
        return out
    # Only bracketed pieces are iterated, flattened to one column of points.
    c = coeffs[rows]
    dc = derivative_coeffs(c, 1)
    a, b = lo[rows, piece][:, None], hi[rows, piece][:, None]
    fa, fb = f_lo[rows, piece][:, None], f_hi[rows, piece][:, None]
    rising = fb >= fa
    # Regula falsi start, then Newton steps kept inside the shrinking bracket (bisection fallback).
    denom = fb - fa
    x = np.where(denom != 0.0, a - fa * (b - a) / np.where(denom != 0.0, denom, 1.0), a)
    x = np.clip(x, a, b)
    # An entry stops once its step, or |f(x) * step|, is negligible: the value of the function
    # whose stationary point this is then errs by less than that product. Near a double root
    # Newton slows down, so converged entries leave the active set instead of waiting.
    tol = _VALUE_TOL * np.abs(c).max(axis=-1, keepdims=True)
    done = np.empty_like(x)
    active = np.arange(x.shape[0])
    last_step = np.zeros_like(x)
    for _ in range(_MAX_NEWTON_STEPS):
        fx = horner(c, x)
        right = (fx < 0.0) == rising  # the root lies to the right of x
        a = np.where(right, x, a)
        b = np.where(right, b, x)
        dfx = horner(dc, x)
        step = fx / np.where(dfx != 0.0, dfx, np.inf)
        # Plain Newton slows to a constant ratio r = 1 - 1/k at a root of multiplicity k (the
        # zero end conditions make double and triple roots common): scale the step by k.
        ratio = step / np.where(last_step != 0.0, last_step, np.inf)
        slowed = (ratio > 0.3) & (ratio < 0.8)
        k = np.where(slowed, np.rint(1.0 / (1.0 - np.where(slowed, ratio, 0.0))), 1.0)
        last_step = step
        newton = x - k * step
        # Rounding can put a converged step a hair outside the bracket: allow it, then clip.
        ok = (newton >= a - _STEP_TOL) & (newton <= b + _STEP_TOL) & (dfx != 0.0)
        small = (np.abs(step) <= _STEP_TOL) | (np.abs(fx * step) <= tol)
        stop = ((ok & small) | (fx == 0.0) | (b - a <= _STEP_TOL))[:, 0]
        # A stopping entry keeps the point the test was made at: near a multiple root f and f'
        # are both rounding noise there, and the step they give can be large and meaningless.
        done[active[stop]] = x[stop]
        x = np.where(ok, np.clip(newton, a, b), 0.5 * (a + b))
        keep = ~stop
        if not np.any(keep):
            break
        active, x, a, b, c, dc, rising, tol, last_step = (
            v[keep] for v in (active, x, a, b, c, dc, rising, tol, last_step)
        )
    else:
        done[active] = x
    x = done
    out[rows, piece] = x[:, 0]
    return out


def _linear_root(c: np.ndarray) -> np.ndarray:
    """Root in ``[0, 1]`` of ``c0 + c1 x`` as ``(..., 1)``; ``0`` where there is none."""
    c0, c1 = c[..., 0], c[..., 1]
    ok = c1 != 0.0
    x = np.where(ok, -c0 / np.where(ok, c1, 1.0), 0.0)
    x = np.where((x >= 0.0) & (x <= 1.0), x, 0.0)
    return x[..., None]


def _quadratic_roots(c: np.ndarray) -> np.ndarray:
    """Real roots in ``[0, 1]`` of ``c0 + c1 x + c2 x^2``, sorted, ``(..., 2)``; 0 if missing."""
    c0, c1, c2 = c[..., 0], c[..., 1], c[..., 2]
    # A negative discriminant is clamped to 0, which yields the vertex -c1 / (2 c2): a harmless
    # extra point for complex roots, and the double root when rounding pushed it below zero.
    disc = np.maximum(c1 * c1 - 4.0 * c2 * c0, 0.0)
    # The cancellation-free form: q = -(c1 + sign(c1) sqrt(disc)) / 2, roots q / c2 and c0 / q.
    q = -0.5 * (c1 + np.copysign(np.sqrt(disc), c1))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = np.where(c2 != 0.0, q / np.where(c2 != 0.0, c2, 1.0), np.nan)
        r2 = np.where(q != 0.0, c0 / np.where(q != 0.0, q, 1.0), np.nan)
    roots = np.stack([r1, r2], axis=-1)
    roots = np.where((roots >= 0.0) & (roots <= 1.0), roots, 0.0)
    linear = _linear_root(c[..., :2])  # c2 == 0 exactly: the quadratic is a line
    roots = np.where((c2 == 0.0)[..., None], np.concatenate([linear, linear], -1), roots)
    return np.sort(roots, axis=-1)


_BERNSTEIN = {d: bernstein_matrix(d) for d in (4, 5)}
# Both span ends and three interior points: their exact values tighten the bound a span's hull
# must beat before its interior is searched (measured on random candidates of the paper
# benchmark: 10-15 % fewer spans searched than with the ends alone).
_PROBE_X = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
_PROBES = {d: _PROBE_X[None, :] ** np.arange(d + 1)[:, None] for d in (4, 5)}


@dataclass(frozen=True)
class Extrema:
    """Extreme values over the whole motion: ``maximum``/``minimum`` ``(m, 4, dof)``.

    The middle axis is the derivative order: position (rad), velocity (rad/s), acceleration
    (rad/s^2), jerk (rad/s^3).
    """

    maximum: np.ndarray
    minimum: np.ndarray

    @property
    def peak(self) -> np.ndarray:
        """Largest modulus ``max(|max|, |min|)``, ``(m, 4, dof)``."""
        return np.maximum(np.abs(self.maximum), np.abs(self.minimum))


def _span_ranges(
    coeffs: np.ndarray,
    spans: np.ndarray,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    scale_limits: np.ndarray | None = None,
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Max and min per span of derivatives 0..3, ``(m, S, dof)`` each, exact wherever it matters.

    Jerk and acceleration are exact on every span: their stationary points come in closed form,
    which costs less than deciding where to look. For velocity and position (Newton levels) a
    span's interior is searched only if its Bernstein hull reaches beyond the exact values at
    the probe points of all spans, and beyond ``lower``/``upper`` ``(4, dof)`` when given;
    elsewhere the probe values stand, which cannot change the maximum over spans (nor, with
    bounds, the excess over them). With ``scale_limits`` ``(3, dof)`` (velocity, acceleration and
    jerk limits), spans whose velocity could set the time scale of :func:`limit_check` are
    searched too.
    """
    local = np.ascontiguousarray(np.moveaxis(coeffs, 2, -1))  # (m, S, dof, 6)
    inv_h = 1.0 / spans[:, :, None, None]
    polys = [derivative_coeffs(local, order) * inv_h**order for order in range(4)]
    span_max: list[np.ndarray] = [None] * 4  # type: ignore[list-item]
    span_min: list[np.ndarray] = [None] * 4  # type: ignore[list-item]
    ends = np.zeros(local.shape[:-1] + (2,))
    ends[..., 1] = 1.0
    jerk_roots = _quadratic_roots(derivative_coeffs(local, 3))
    snap_root = _linear_root(derivative_coeffs(local, 4))
    for order, roots in ((3, snap_root), (2, jerk_roots)):
        values = horner(polys[order], np.concatenate([ends, roots], axis=-1))
        span_max[order], span_min[order] = _max_last(values), _min_last(values)
    hulls = {}
    for order in (0, 1):
        values = polys[order] @ _PROBES[polys[order].shape[-1] - 1]
        span_max[order], span_min[order] = _max_last(values), _min_last(values)
        hull = polys[order] @ _BERNSTEIN[polys[order].shape[-1] - 1]
        hulls[order] = (_max_last(hull), _min_last(hull))
    need = {}
    for order in (0, 1):
        cap_hi = span_max[order].max(axis=1, keepdims=True)
        cap_lo = span_min[order].min(axis=1, keepdims=True)
        if upper is not None:
            assert lower is not None  # the bounds come as a pair (limit_check)
            cap_hi = np.maximum(cap_hi, upper[order])
            cap_lo = np.minimum(cap_lo, lower[order])
        need[order] = (hulls[order][0] > cap_hi) | (hulls[order][1] < cap_lo)
    if scale_limits is not None:
        known = np.max(
            [r.max(axis=(1, 2)) for r in _scale_ratios(span_max, span_min, scale_limits)], axis=0
        )
        # Order 0 (position) is never read for velocity alone, hence the placeholders.
        hull_ratio = _scale_ratios(
            [None, hulls[1][0]],  # type: ignore[list-item]
            [None, hulls[1][1]],  # type: ignore[list-item]
            scale_limits[:1],
        )[0]
        need[1] = need[1] | (hull_ratio > known[:, None, None])
    rows = need[0] | need[1]
    if np.any(rows):
        # Acceleration roots on the pieces cut by the jerk roots: velocity's stationary points.
        acc_roots = _roots_on_pieces(derivative_coeffs(local[rows], 2), jerk_roots[rows])
        _update(span_max[1], span_min[1], need[1], polys[1], acc_roots[need[1][rows]])
        if np.any(need[0]):
            # Velocity roots on the pieces cut by the acceleration roots: position's.
            vel_roots = _roots_on_pieces(
                derivative_coeffs(local[need[0]], 1), acc_roots[need[0][rows]]
            )
            _update(span_max[0], span_min[0], need[0], polys[0], vel_roots)
    return span_max, span_min


def _update(
    span_max: np.ndarray, span_min: np.ndarray, mask: np.ndarray, poly: np.ndarray, x: np.ndarray
) -> None:
    """Widen the span ranges where ``mask`` to the values of ``poly`` at the points ``x``."""
    if x.shape[0] == 0:
        return
    values = horner(poly[mask], x)
    span_max[mask] = np.maximum(span_max[mask], _max_last(values))
    span_min[mask] = np.minimum(span_min[mask], _min_last(values))


def _scale_ratios(
    highs: list[np.ndarray], lows: list[np.ndarray], limits: np.ndarray
) -> list[np.ndarray]:
    """``(peak / limit) ** (1 / r)`` per span for orders ``r = 1..len(limits)``: the uniform time
    scale that brings that span's peak to its limit (derivative ``r`` scales as ``c ** -r``)."""
    return [
        (np.maximum(np.abs(highs[r]), np.abs(lows[r])) / limits[r - 1]) ** (1.0 / r)
        for r in range(1, len(limits) + 1)
    ]


def extrema(coeffs: np.ndarray, spans: np.ndarray) -> Extrema:
    """Exact extrema of position, velocity, acceleration and jerk for a batch of piecewise quintics.

    Parameters
    ----------
    coeffs : (m, S, 6, dof)
        Local Taylor coefficients per span (:func:`hybridplan.trajectory.spline.build_batch`).
    spans : (m, S)
        Span lengths in seconds.
    """
    span_max, span_min = _span_ranges(coeffs, spans)
    return Extrema(
        np.stack([v.max(axis=1) for v in span_max], axis=1),
        np.stack([v.min(axis=1) for v in span_min], axis=1),
    )


@dataclass(frozen=True)
class LimitCheck:
    """Exact limit check of a batch.

    ``excess`` ``(m, 4, dof)`` >= 0: how far each derivative (position, velocity, acceleration,
    jerk) leaves its band. ``time_scale`` ``(m,)``: the smallest factor ``c`` such that the
    trajectory with every interval multiplied by ``c`` meets the velocity, acceleration and jerk
    limits (derivative ``r`` scales as ``c ** -r``; ``c < 1`` means the candidate could run
    faster); ``inf`` where the position band is left, which no time scaling repairs.
    ``time_scale_error`` ``(m,)``: a proven bound on the relative error of ``time_scale`` from
    the rounding of the extrema (:data:`VALUE_ERROR`); a factor ``c (1 + e)`` with ``e`` above
    it meets the limits.
    """

    excess: np.ndarray
    time_scale: np.ndarray
    time_scale_error: np.ndarray


# A proven bound on the error of an extreme value, relative to the sum of the moduli of its
# span polynomial's coefficients (in x, as evaluated): Horner's rounding on [0, 1] is at most
# 2 d u (d = 5, u = 2**-53: 1.1e-15); where a stationary point comes from Newton, the stop
# rule |f(x) step| <= 1e-15 max|c_f| bounds the value's distance to the stationary value by
# about d times that (5e-15). Measured against exact rational arithmetic on the paper
# benchmark: at most 8.6e-16.
VALUE_ERROR = 1e-13
# (6, 3): |coefficients| of a quintic in x, times row j column r - 1, summed, give the sum of
# the |coefficients| of its derivative r = 1, 2, 3 (the falling factorials j! / (j - r)!).
_DERIVATIVE_WEIGHTS = np.array([[float(math.perm(j, r)) for r in (1, 2, 3)] for j in range(6)])


def limit_check(
    coeffs: np.ndarray, spans: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> LimitCheck:
    """Exact excess over the bands ``lower``/``upper`` ``(4, dof)`` and the exact time scale.

    The bands are position bounds, then ``-/+`` velocity, acceleration and jerk limits (these
    three symmetric). Cheaper than :func:`extrema`: only spans that could exceed a band or set
    the time scale are searched, which leaves both results exact.
    """
    limits = upper[1:]
    span_max, span_min = _span_ranges(coeffs, spans, lower, upper, scale_limits=limits)
    excess = np.empty((coeffs.shape[0], 4, coeffs.shape[-1]))
    for order in range(4):
        excess[:, order] = np.maximum(span_max[order].max(axis=1) - upper[order], 0.0)
        excess[:, order] += np.maximum(lower[order] - span_min[order].min(axis=1), 0.0)
    ratios = _scale_ratios(span_max, span_min, limits)
    time_scale = np.max([r.max(axis=(1, 2)) for r in ratios], axis=0)
    # The same with every span's peak raised by its proven error: no true peak can need more.
    # (m, S, dof, 3): the sums of |coefficients| of velocity, acceleration and jerk in x (one
    # matrix product; a stacked matmul of tiny matrices is several times slower).
    sums = np.tensordot(np.abs(coeffs), _DERIVATIVE_WEIGHTS[: coeffs.shape[2]], axes=(2, 0))
    inv_h = 1.0 / spans[:, :, None]
    safe = np.zeros(coeffs.shape[0])
    for r in range(1, 4):
        padded = np.maximum(np.abs(span_max[r]), np.abs(span_min[r]))
        padded += VALUE_ERROR * sums[..., r - 1] * inv_h**r
        # The root is monotone: taken of each candidate's largest ratio only (a bound needs no
        # bit-exact ordering), it costs m powers instead of m * S * dof.
        safe = np.maximum(safe, (padded / limits[r - 1]).max(axis=(1, 2)) ** (1.0 / r))
    with np.errstate(invalid="ignore", divide="ignore"):
        time_scale_error = np.where(time_scale > 0, safe / time_scale - 1.0, np.inf)
    time_scale[excess[:, 0].max(axis=1) > 0] = np.inf
    return LimitCheck(excess, time_scale, time_scale_error)


def critical_points(coeffs: np.ndarray) -> list[np.ndarray]:
    """Where each derivative can take its extreme values on every span, in local ``x``.

    Parameters
    ----------
    coeffs : (m, S, 6, dof)
        Local Taylor coefficients per span (:func:`hybridplan.trajectory.spline.build_batch`).

    Returns
    -------
    list of 4 arrays
        Entry ``r`` (position, velocity, acceleration, jerk) has shape ``(m, S, dof, 6 - r)``:
        the span ends ``0`` and ``1``, then the ``4 - r`` candidate roots of derivative ``r + 1``
        from the same cascade as :func:`extrema` (a missing root is the left end of its piece,
        so some points repeat). The maximum modulus of derivative ``r`` on the span is its
        largest modulus at these points.
    """
    local = np.ascontiguousarray(np.moveaxis(coeffs, 2, -1))  # (m, S, dof, 6)
    shape = local.shape[:-1]
    flat = local.reshape(-1, local.shape[-1])
    snap_root = _linear_root(derivative_coeffs(flat, 4))
    jerk_roots = _quadratic_roots(derivative_coeffs(flat, 3))
    acc_roots = _roots_on_pieces(derivative_coeffs(flat, 2), jerk_roots)
    vel_roots = _roots_on_pieces(derivative_coeffs(flat, 1), acc_roots)
    ends = np.zeros((flat.shape[0], 2))
    ends[:, 1] = 1.0
    return [
        np.concatenate([ends, roots], axis=-1).reshape(shape + (2 + roots.shape[-1],))
        for roots in (vel_roots, acc_roots, jerk_roots, snap_root)
    ]
