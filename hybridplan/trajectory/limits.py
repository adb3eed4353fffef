"""Exact extrema of position, velocity, acceleration and jerk, vectorised over candidates.

Each derivative of a span quintic takes its extreme values at a span end or at a real root of
the next derivative; :mod:`hybridplan.trajectory.cascade` finds every such root on every span
(closed form for the snap and the jerk, bracketed Newton for the acceleration and the velocity)
and evaluates the derivatives there. Not sampled (sampling misses peaks) and not the
control-point hull (conservative: it forbids feasible fast trajectories).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cascade import ROOT_SLOTS, ranges

# A proven bound on the error of an extreme value, relative to the sum of the moduli of its
# span polynomial's coefficients (in x, as evaluated): Horner's rounding on [0, 1] is at most
# 2 d u (d = 5, u = 2**-53: 1.1e-15); where a stationary point comes from Newton, the stop
# rule |f(x) step| <= 1e-15 max|c_f| (cascade.VALUE_TOL) bounds the value's distance to the
# stationary value by about d times that (5e-15); the scaling by the span length adds a few
# roundings. Measured against exact rational arithmetic on the paper benchmark: at most 8.6e-16.
VALUE_ERROR = 1e-13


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


def extrema(coeffs: np.ndarray, spans: np.ndarray) -> Extrema:
    """Exact extrema of position, velocity, acceleration and jerk for a batch of piecewise quintics.

    Parameters
    ----------
    coeffs : (m, S, 6, dof)
        Local Taylor coefficients per span (:func:`hybridplan.trajectory.spline.build_batch`).
    spans : (m, S)
        Span lengths in seconds.
    """
    found = ranges(coeffs, spans, VALUE_ERROR)
    return Extrema(found.high, found.low)


@dataclass(frozen=True)
class LimitCheck:
    """Exact limit check of a batch.

    ``excess`` ``(m, 4, dof)`` >= 0: how far each derivative (position, velocity, acceleration,
    jerk) leaves its band. ``time_scale`` ``(m,)``: the smallest factor ``c`` such that the
    trajectory with every interval multiplied by ``c`` meets the velocity, acceleration and jerk
    limits (derivative ``r`` scales as ``c ** -r``; ``c < 1`` means the candidate could run
    faster); ``inf`` where the position band is left, which no time scaling repairs.
    ``time_scale_error`` ``(m,)``: a proven bound on the relative error of ``time_scale`` from
    the rounding of the extrema (:data:`VALUE_ERROR`); a factor
    ``c (1 + e)`` with ``e`` above it meets the limits.
    """

    excess: np.ndarray
    time_scale: np.ndarray
    time_scale_error: np.ndarray


def limit_check(
    coeffs: np.ndarray, spans: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> LimitCheck:
    """Exact excess over the bands ``lower``/``upper`` ``(4, dof)`` and the exact time scale.

    The bands are position bounds, then ``-/+`` velocity, acceleration and jerk limits (these
    three symmetric).
    """
    found = ranges(coeffs, spans, VALUE_ERROR)
    excess = np.maximum(found.high - upper, 0.0) + np.maximum(lower - found.low, 0.0)
    # (peak / limit) ** (1 / r) for derivative r = 1, 2, 3: the uniform time scale that brings
    # that peak to its limit (derivative r scales as c ** -r). The same of the proven bounds on
    # the peaks: no true peak can need more.
    limits, orders = upper[1:], np.arange(1, 4)[:, None]
    peaks = np.maximum(np.abs(found.high[:, 1:]), np.abs(found.low[:, 1:]))
    time_scale = ((peaks / limits) ** (1.0 / orders)).max(axis=(1, 2))
    safe = ((found.bound[:, 1:] / limits) ** (1.0 / orders)).max(axis=(1, 2))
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
    roots = ranges(coeffs, np.ones(np.shape(coeffs)[:2]), VALUE_ERROR, points=True).points
    ends = np.zeros(roots.shape[:-1] + (2,))
    ends[..., 1] = 1.0
    return [np.concatenate([ends, roots[..., a:b]], axis=-1) for a, b in ROOT_SLOTS]
