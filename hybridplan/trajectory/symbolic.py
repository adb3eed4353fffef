"""The via-point spline as CasADi expressions of the intervals ``h``.

:func:`hybridplan.trajectory.spline.build` is the one definition of the spline; here it runs on
CasADi SX instead of numpy, which gives exact derivatives of everything (control points, span
polynomials, jerk integral) with respect to ``h`` for the Ipopt refinement, and a
``casadi.Function`` that can be mapped over a swarm.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from ..config import VirtualPoints
from .spline import N_COEFFS, build, n_intervals


class CasadiOps:
    """Array backend for :func:`hybridplan.trajectory.spline.build` on CasADi SX.

    Per-point values are ``(P, 1)`` columns, per-span matrices ``(S, dof)``.
    """

    @staticmethod
    def rows(x: np.ndarray | ca.SX | ca.DM) -> int:
        return int(x.shape[0])

    @staticmethod
    def cols(x: np.ndarray | ca.SX | ca.DM) -> int:
        return int(x.shape[1])

    @staticmethod
    def entry(h: ca.SX, k: int) -> ca.SX:
        return h[k]

    @staticmethod
    def row(x: np.ndarray | ca.SX | ca.DM, k: int) -> ca.SX | ca.DM:
        if isinstance(x, np.ndarray):
            return ca.DM(x[k][None, :])
        return x[k, :]

    @staticmethod
    def stack(items: list) -> ca.SX:
        return ca.vertcat(*items)

    @staticmethod
    def gather(x: ca.SX, index: list[int]) -> ca.SX:
        return x[index]

    @staticmethod
    def pick(x: ca.SX, point: int) -> ca.SX:
        return x[point]

    @staticmethod
    def first(x: ca.SX, count: int) -> ca.SX:
        return x[:count]

    @staticmethod
    def zeros(rows: int, cols: int) -> ca.SX:
        return ca.SX.zeros(rows, cols)

    @staticmethod
    def set(a: ca.SX, r: int, c: int, value: ca.SX) -> ca.SX:
        a[r, c] = value
        return a

    @staticmethod
    def set_row(a: ca.SX, r: int, value: ca.SX) -> ca.SX:
        a[r, :] = value
        return a

    @staticmethod
    def solve(a: ca.SX, b: ca.SX) -> ca.SX:
        # A symbolic solve cannot pivot; one step of iterative refinement recovers the accuracy
        # of the numpy path's pivoted LU at large interval ratios.
        x = ca.solve(a, b)
        return x + ca.solve(a, b - ca.mtimes(a, x))

    @staticmethod
    def per_span(x: ca.SX, ctrl: ca.SX) -> ca.SX:
        return ca.repmat(x, 1, ctrl.shape[1])

    @staticmethod
    def span_rows(ctrl: ca.SX, offset: int, count: int) -> ca.SX:
        return ctrl[offset : offset + count, :]

    @staticmethod
    def sum_spans(x: ca.SX) -> ca.SX:
        return ca.sum1(x)

    @staticmethod
    def sum_joints(x: ca.SX) -> ca.SX:
        return ca.sum2(x)

    @staticmethod
    def sqrt(x: ca.SX) -> ca.SX:
        # sqrt has an infinite derivative at 0: for a joint that never moves the chain rule
        # would give Ipopt 0 * inf = NaN. The branch keeps the value and makes that gradient 0.
        return ca.if_else(x > 0, ca.sqrt(x), 0)


@lru_cache(maxsize=32)
def spline_function(n_via: int, dof: int, mode: VirtualPoints = "free") -> ca.Function:
    """``casadi.Function`` ``(h, via, boundary) -> (coeffs, intervals, duration, jerk_rms, jerk)``.

    Inputs: ``h`` ``(n_h, 1)`` s, ``via`` ``(n, dof)`` rad, ``boundary`` ``(6, dof)``: rows
    start v, a, j then end v, a, j (SI). Outputs: ``coeffs`` ``(6 * S, dof)`` with row
    ``order * S + span`` the local Taylor coefficient of that order on that span (as in
    :func:`hybridplan.trajectory.spline.build`), ``intervals`` ``(S, 1)`` s, ``duration`` (S1, s),
    ``jerk_rms`` ``(1, dof)`` and ``jerk`` (S2, rad/s^3).
    """
    n_h = n_intervals(n_via, mode)
    h = ca.SX.sym("h", n_h)
    via = ca.SX.sym("via", n_via, dof)
    bc = ca.SX.sym("boundary", 6, dof)
    boundary = [bc[0:3, :], bc[3:6, :]]
    out = build(CasadiOps(), h, via, boundary, mode)
    coeffs = ca.vertcat(*out.coeffs)
    assert coeffs.shape == (N_COEFFS * (n_via + 1), dof)
    return ca.Function(
        "via_point_spline",
        [h, via, bc],
        [coeffs, out.intervals, out.duration, out.jerk_rms, out.jerk_objective],
        ["h", "via", "boundary"],
        ["coeffs", "intervals", "duration", "jerk_rms", "jerk"],
    )


def evaluate_symbolic(
    h: np.ndarray, via: np.ndarray, boundary: np.ndarray, mode: VirtualPoints = "free"
) -> dict[str, np.ndarray]:
    """Evaluate :func:`spline_function` numerically for a batch ``h`` ``(m, n_h)`` via ``map``.

    Returns numpy arrays shaped like :func:`hybridplan.trajectory.spline.build_batch`: ``coeffs``
    ``(m, S, 6, dof)``, ``intervals`` ``(m, S)``, ``duration`` ``(m,)``, ``jerk_rms``
    ``(m, dof)``, ``jerk`` ``(m,)``.
    """
    n, dof = via.shape
    m = h.shape[0]
    fn = spline_function(n, dof, mode).map(m)
    res = fn(h.T, ca.repmat(ca.DM(via), 1, m), ca.repmat(ca.DM(boundary.reshape(6, dof)), 1, m))
    n_spans = n + 1
    coeffs = np.asarray(res[0]).reshape(N_COEFFS, n_spans, m, dof).transpose(2, 1, 0, 3)
    return {
        "coeffs": coeffs,
        "intervals": np.asarray(res[1]).T,
        "duration": np.asarray(res[2]).ravel(),
        "jerk_rms": np.asarray(res[3]).reshape(m, dof),
        "jerk": np.asarray(res[4]).ravel(),
    }
