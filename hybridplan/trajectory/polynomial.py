"""Stacked polynomials (ascending coefficients on the last axis): derivatives, values, bounds.

Every span of a via-point trajectory is a polynomial in its local coordinate ``x`` in ``[0, 1]``
(:mod:`hybridplan.trajectory.spline`); the exact limits, the collision certificate and the
refinement's working sets all work on these arrays. Written by hand because numpy's
``polynomial`` module evaluates one polynomial at a time, not stacks of them.
"""

from __future__ import annotations

import math

import numpy as np


def derivative_coeffs(coeffs: np.ndarray, order: int) -> np.ndarray:
    """``x``-derivative ``order`` of polynomials with ascending coefficients on the last axis."""
    deg = coeffs.shape[-1] - 1
    k = np.arange(order, deg + 1)
    falling = np.ones(k.shape)
    for i in range(order):
        falling = falling * (k - i)
    return coeffs[..., order:] * falling


def horner(coeffs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Evaluate polynomials with ascending coefficients ``coeffs (..., d+1)`` at ``x (..., K)``."""
    if coeffs.shape[-1] == 1:  # a constant
        return coeffs * np.ones_like(x)
    out = coeffs[..., -1:] * x + coeffs[..., -2:-1]
    for i in range(coeffs.shape[-1] - 3, -1, -1):
        out = out * x + coeffs[..., i : i + 1]
    return out


def bernstein_matrix(degree: int) -> np.ndarray:
    """``M`` with ``bernstein = monomial @ M``; the Bernstein coefficients bound it on [0, 1]."""
    m = np.zeros((degree + 1, degree + 1))
    for i in range(degree + 1):
        for j in range(i + 1):
            m[j, i] = math.comb(i, j) / math.comb(degree, j)
    return m
