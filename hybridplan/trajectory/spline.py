"""The quintic via-point B-spline of Zhang & Shi (2021), section 3, made precise.

``n`` real via-points ``q_0 .. q_{n-1}`` are passed at times ``t_0 < t_1 < ... < t_{n-1}``; two
virtual points (not interpolated) add the knots ``tv_1`` in the first and ``tv_2`` in the last real
interval, so the time sequence ``t_0 < tv_1 < t_1 < ... < t_{n-2} < tv_2 < t_{n-1}`` has ``n + 2``
entries and ``n + 1`` intervals. The clamped knot vector repeats ``t_0`` and ``t_{n-1}`` six times
and holds every interior time once, giving ``N = n + 6`` control points, fixed by ``n``
interpolation conditions and velocity, acceleration and jerk at both ends.

One definition of that construction, :func:`build`, is written against a tiny array backend, so the
same code yields the CasADi expressions of ``h`` used by the refinement
(:mod:`hybridplan.trajectory.symbolic`) and a numpy evaluation of a whole batch
(:class:`NumpyBatch`). The swarm's batches go through :func:`build_batch`, one compiled loop that
takes the same steps candidate by candidate (3.5-4 times faster on the paper benchmark's batches
of 100) and is tested against the numpy evaluation of the definition. Its output
is the local Taylor form of every knot span: on span ``s`` of length ``h_s`` and local coordinate
``x = (t - t_s) / h_s`` in ``[0, 1]``, ``q(t) = sum_r b[s, r] x**r``; the ``r``-th time
derivative is ``h_s**-r`` times the ``r``-th ``x`` derivative. Time is normalised by the duration
(eq. 9) and every derivative row is scaled by its span length, so the boundary system stays well
conditioned even for interval ratios of 100 and more.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from scipy.interpolate import BSpline

from .._compiled import kernel_array
from .._validation import as_float_array, check_number
from ..config import BoundaryConditions, VirtualPoints
from ..errors import InvalidInput

DEGREE = 5
N_COEFFS = DEGREE + 1

# 3-point Gauss-Legendre on [0, 1]: exact for the squared jerk, a quartic in x on each span.
_GAUSS_X = (0.5 - 0.5 * math.sqrt(0.6), 0.5, 0.5 + 0.5 * math.sqrt(0.6))
_GAUSS_W = (5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0)
_INV_FACTORIAL = tuple(1.0 / math.factorial(r) for r in range(N_COEFFS))


def n_intervals(n_via: int, mode: VirtualPoints) -> int:
    """Length of the decision vector ``h`` for ``n_via`` via-points."""
    return n_via + 1 if mode == "free" else n_via - 1


def _full_intervals(h: list, mode: VirtualPoints) -> list:
    """The ``n + 1`` intervals of the time sequence (virtual points included) from ``h``.

    In ``"midpoint"`` mode the virtual points halve the first and last real interval; with only
    two via-points there is one real interval and they sit at its thirds.
    """
    if mode == "free":
        return list(h)
    if len(h) == 1:
        third = h[0] / 3.0
        return [third, third, third]
    first, last = h[0] / 2.0, h[-1] / 2.0
    return [first, first, *h[1:-1], last, last]


def _basis_derivatives(window: list, u: Any, n_ders: int) -> list[list[Any]]:
    """Non-zero quintic basis functions and their ``u``-derivatives (Piegl & Tiller, A2.3).

    ``window`` holds the ten knots ``u_{i-4} .. u_{i+5}`` around the span ``[u_i, u_{i+1})`` and
    ``u`` the evaluation points, elementwise. Returns ``ders[k][j]``, the ``k``-th derivative of
    ``N_{i-5+j}``. Only ``+ - * /`` are used so that numpy arrays and CasADi SX both work; the span
    index is known from the structure of the knot vector, so no search (and no branch) is needed.
    Written by hand because neither scipy nor CasADi gives basis values as expressions of knots.
    """
    p = DEGREE
    # Entries are floats, numpy arrays or CasADi SX; None marks a slot not yet written.
    left: list[Any] = [None] * (p + 1)
    right: list[Any] = [None] * (p + 1)
    ndu: list[list[Any]] = [[None] * (p + 1) for _ in range(p + 1)]
    ndu[0][0] = 1.0
    for j in range(1, p + 1):
        left[j] = u - window[p - j]  # u - u_{i+1-j}
        right[j] = window[p - 1 + j] - u  # u_{i+j} - u
        saved = 0.0
        for r in range(j):
            ndu[j][r] = right[r + 1] + left[j - r]
            temp = ndu[r][j - 1] / ndu[j][r]
            ndu[r][j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j][j] = saved
    ders: list[list[Any]] = [[ndu[j][p] for j in range(p + 1)]] + [
        [None] * (p + 1) for _ in range(n_ders)
    ]
    for r in range(p + 1):
        a: list[list[Any]] = [[None] * (p + 1), [None] * (p + 1)]
        s1, s2 = 0, 1
        a[0][0] = 1.0
        for k in range(1, n_ders + 1):
            d = 0.0
            rk, pk = r - k, p - k
            if r >= k:
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk]
                d = a[s2][0] * ndu[rk][pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j]
                d = d + a[s2][j] * ndu[rk + j][pk]
            if r <= pk:
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r]
                d = d + a[s2][k] * ndu[r][pk]
            ders[k][r] = d
            s1, s2 = s2, s1
    factor = p
    for k in range(1, n_ders + 1):
        for j in range(p + 1):
            ders[k][j] = ders[k][j] * factor
        factor *= p - k
    return ders


@dataclass
class Construction:
    """Output of :func:`build` in the backend's array types.

    ``coeffs[r]`` is ``b[:, r, :]`` over spans: numpy ``(m, S, dof)`` or CasADi ``(S, dof)``.
    """

    intervals: Any  # (n+1) full intervals: numpy (m, n+1), CasADi (n+1, 1)
    duration: Any
    knots: Any  # normalised to [0, 1]: numpy (m, n+12), CasADi (n+12, 1)
    control_points: Any  # numpy (m, N, dof), CasADi (N, dof)
    coeffs: Any  # list of 6 per-order arrays; build_batch stacks them to numpy (m, S, 6, dof)
    jerk_rms: Any  # per joint sqrt(1/T int jerk^2): numpy (m, dof), CasADi (1, dof)
    jerk_objective: Any  # S2 = sum over joints: numpy (m,), CasADi scalar


def build(ops: Any, h: Any, via: Any, boundary: Any, mode: VirtualPoints) -> Construction:
    """Solve the boundary system and return the Taylor form of every span.

    ``h`` are the decision intervals (backend array), ``via`` the ``(n, dof)`` via-points and
    ``boundary`` the ``(2, 3, dof)`` end conditions ([start, end] x [v, a, j]), both constants or
    backend expressions. ``ops`` is :class:`NumpyBatch` or
    :class:`hybridplan.trajectory.symbolic.CasadiOps`.
    """
    n = ops.rows(via)
    n_h = n_intervals(n, mode)
    full = _full_intervals([ops.entry(h, k) for k in range(n_h)], mode)
    n_spans = n + 1
    times = [0.0]
    for step in full:
        times.append(times[-1] + step)
    duration = times[-1]
    interior = [t / duration for t in times[1:-1]]
    knots = ops.stack([0.0] * N_COEFFS + interior + [1.0] * N_COEFFS)
    n_ctrl = n + N_COEFFS

    # Points: the left end of every span, then u = 1 (right end of the last span).
    span_of = list(range(DEGREE, DEGREE + n_spans)) + [DEGREE + n]
    u_index = list(range(DEGREE, DEGREE + n_spans)) + [DEGREE + n + 1]
    window = [ops.gather(knots, [i - 4 + w for i in span_of]) for w in range(2 * DEGREE)]
    u = ops.gather(knots, u_index)
    width = ops.gather(knots, [i + 1 for i in span_of]) - ops.gather(knots, span_of)
    ders = _basis_derivatives(window, u, DEGREE)
    # Derivatives in local span units (d/dx = width * d/du) keep every row of order one.
    scale = 1.0
    for k in range(1, DEGREE + 1):
        scale = scale * width
        ders[k] = [d * scale for d in ders[k]]

    system = ops.zeros(n_ctrl, n_ctrl)
    rhs = ops.zeros(n_ctrl, ops.cols(via))
    rows: list[tuple[int, int, int, Any]] = []  # (point, order, first column, right-hand side)
    rows.append((0, 0, 0, ops.row(via, 0)))
    for order in (1, 2, 3):
        rows.append((0, order, 0, ops.row(boundary[0], order - 1) * full[0] ** order))
    for k in range(1, n - 1):  # interior real via-point k sits at the left end of span k + 1
        rows.append((k + 1, 0, k + 1, ops.row(via, k)))
    rows.append((n_spans, 0, n, ops.row(via, n - 1)))
    for order in (1, 2, 3):
        rows.append((n_spans, order, n, ops.row(boundary[1], order - 1) * full[-1] ** order))
    for r, (point, order, col, value) in enumerate(rows):
        for j in range(N_COEFFS):
            system = ops.set(system, r, col + j, ops.pick(ders[order][j], point))
        rhs = ops.set_row(rhs, r, value)
    ctrl = ops.solve(system, rhs)

    coeffs = []
    for order in range(N_COEFFS):
        inv_fact = _INV_FACTORIAL[order]
        acc = 0.0
        for j in range(N_COEFFS):
            weight = ops.first(ders[order][j], n_spans) * inv_fact
            acc = acc + ops.per_span(weight, ctrl) * ops.span_rows(ctrl, j, n_spans)
        coeffs.append(acc)

    # Exact jerk integral: jerk = h_s**-3 * (6 b3 + 24 b4 x + 60 b5 x^2), a quadratic in x.
    span_len = ops.stack(full)
    integral = 0.0
    for x, w in zip(_GAUSS_X, _GAUSS_W):
        jerk = 6.0 * coeffs[3] + 24.0 * x * coeffs[4] + 60.0 * x * x * coeffs[5]
        integral = integral + w * jerk * jerk
    per_span = integral * ops.per_span(span_len ** (-5), ctrl)
    jerk_rms = ops.sqrt(ops.sum_spans(per_span) / duration)
    return Construction(
        intervals=span_len,
        duration=duration,
        knots=knots,
        control_points=ctrl,
        coeffs=coeffs,
        jerk_rms=jerk_rms,
        jerk_objective=ops.sum_joints(jerk_rms),
    )


class NumpyBatch:
    """Array backend for :func:`build` over a batch of ``m`` candidates: the definition
    evaluated with numpy, which :func:`build_batch`'s compiled loop is checked against.

    Per-candidate scalars are ``(m, 1)``, per-point values ``(m, P)``, per-span matrices
    ``(m, S, dof)``; the boundary systems are solved together by one batched LU.
    """

    @staticmethod
    def rows(x: np.ndarray) -> int:
        return x.shape[0]

    @staticmethod
    def cols(x: np.ndarray) -> int:
        return x.shape[1]

    @staticmethod
    def entry(h: np.ndarray, k: int) -> np.ndarray:
        return h[:, k : k + 1]

    @staticmethod
    def row(x: np.ndarray, k: int) -> np.ndarray:
        return x[k]

    @staticmethod
    def stack(items: list) -> np.ndarray:
        m = next(np.shape(v)[0] for v in items if np.ndim(v))
        return np.concatenate([np.broadcast_to(v, (m, 1)) for v in items], axis=1)

    @staticmethod
    def gather(x: np.ndarray, index: list[int]) -> np.ndarray:
        return x[:, index]

    @staticmethod
    def pick(x: np.ndarray, point: int) -> np.ndarray:
        return x[:, point]

    @staticmethod
    def first(x: np.ndarray, count: int) -> np.ndarray:
        return x[:, :count]

    def zeros(self, rows: int, cols: int) -> np.ndarray:
        return np.zeros((self.m, rows, cols))

    @staticmethod
    def set(a: np.ndarray, r: int, c: int, value: np.ndarray) -> np.ndarray:
        a[:, r, c] = value
        return a

    @staticmethod
    def set_row(a: np.ndarray, r: int, value: np.ndarray) -> np.ndarray:
        a[:, r, :] = value
        return a

    @staticmethod
    def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.linalg.solve(a, b)

    @staticmethod
    def per_span(x: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
        return x[:, :, None]

    @staticmethod
    def span_rows(ctrl: np.ndarray, offset: int, count: int) -> np.ndarray:
        return ctrl[:, offset : offset + count, :]

    @staticmethod
    def sum_spans(x: np.ndarray) -> np.ndarray:
        return x.sum(axis=1)

    @staticmethod
    def sum_joints(x: np.ndarray) -> np.ndarray:
        return x.sum(axis=-1)

    sqrt = staticmethod(np.sqrt)

    def __init__(self, m: int) -> None:
        self.m = m


def batch_bytes(m: int, n_via: int, dof: int) -> int:
    """About the peak memory (bytes) of evaluating ``m`` candidates through ``n_via`` via-points
    of ``dof`` joints: :func:`build_batch`'s outputs (the Taylor coefficients most of them) and
    the exact limit check's arrays of about the same size (measured: a peak 1.8 times the
    outputs for 200 candidates through 1,000 via-points). Linear in ``m`` and ``n_via``: the
    boundary systems are solved one candidate at a time in one banded workspace."""
    n_ctrl = n_via + N_COEFFS
    n_spans = n_via + 1
    per_candidate = (n_ctrl + n_spans * N_COEFFS + 1) * dof + 2 * n_ctrl + n_spans + 1
    return 2 * 8 * m * per_candidate


def build_batch(
    h: np.ndarray, via: np.ndarray, boundary: np.ndarray, mode: VirtualPoints
) -> Construction:
    """:func:`build` for a batch ``h`` ``(m, n_h)``, in one compiled loop over the candidates
    (:func:`_construct`); the coefficients are ``(m, S, 6, dof)``.

    The same arithmetic as ``build(NumpyBatch(m), ...)`` step for step, except the linear
    solve (a banded elimination here, LAPACK's dense LU there), so the two agree to rounding.
    """
    h = kernel_array(h)
    via = kernel_array(via)
    boundary = kernel_array(boundary)
    m = h.shape[0]
    n, dof = via.shape
    if h.ndim != 2 or h.shape[1] != n_intervals(n, mode) or boundary.shape != (2, 3, dof):
        raise InvalidInput(
            f"build_batch takes intervals (m, {n_intervals(n, mode)}) and end conditions "
            f"(2, 3, {dof}) for {n} via-points in {mode!r} mode, got {h.shape} and {boundary.shape}"
        )
    n_spans = n + 1
    intervals = np.empty((m, n_spans))
    duration = np.empty(m)
    knots = np.empty((m, n + 2 * N_COEFFS))
    ctrl = np.empty((m, n + N_COEFFS, dof))
    coeffs = np.empty((m, n_spans, N_COEFFS, dof))
    jerk_rms = np.empty((m, dof))
    _construct(
        h, via, boundary, mode == "midpoint", intervals, duration, knots, ctrl, coeffs, jerk_rms
    )
    return Construction(
        intervals=intervals,
        duration=duration,
        knots=knots,
        control_points=ctrl,
        coeffs=coeffs,
        jerk_rms=jerk_rms,
        jerk_objective=jerk_rms.sum(axis=-1),
    )


@njit(cache=True)
def _basis_derivatives_at(
    window: np.ndarray, u: float, ndu: np.ndarray, a: np.ndarray, out: np.ndarray
) -> None:
    """:func:`_basis_derivatives` for one point, into ``out[k, j]``; ``ndu`` ``(6, 6)`` and
    ``a`` ``(4, 6)`` are workspaces. The same steps on floats, written again because in a numba
    loop the generic version's lists of lists cost microseconds to build at every call."""
    p = DEGREE
    left = a[2]
    right = a[3]
    ndu[0, 0] = 1.0
    for j in range(1, p + 1):
        left[j] = u - window[p - j]
        right[j] = window[p - 1 + j] - u
        saved = 0.0
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j, j] = saved
    for j in range(p + 1):
        out[0, j] = ndu[j, p]
    for r in range(p + 1):
        s1, s2 = 0, 1
        a[0, 0] = 1.0
        for k in range(1, p + 1):
            d = 0.0
            rk, pk = r - k, p - k
            if r >= k:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d = d + a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, k] = -a[s1, k - 1] / ndu[pk + 1, r]
                d = d + a[s2, k] * ndu[r, pk]
            out[k, r] = d
            s1, s2 = s2, s1
    factor = p
    for k in range(1, p + 1):
        for j in range(p + 1):
            out[k, j] = out[k, j] * factor
        factor *= p - k


# The boundary system's band: a row's six entries start at most 5 columns left of its diagonal
# (the end jerk row) and end at most 5 right of it (the first via-point's row). Stored by
# diagonals: entry (i, c) at [i, c - i + _BAND], room for the 2 * _BAND diagonals above the main
# one that row exchanges can fill.
_BAND = DEGREE
_BAND_WIDTH = 3 * _BAND + 1


@njit(cache=True)
def _solve_banded(a: np.ndarray, b: np.ndarray) -> None:
    """Solve ``A x = b`` in place (``x`` into ``b``; ``a`` overwritten) for the boundary system
    ``A``, stored by diagonals in ``a`` ``(N, _BAND_WIDTH)``: Gaussian elimination with partial
    pivoting restricted to the band.

    Written by hand because a numba loop cannot call LAPACK's banded solver (``dgbsv``) and
    still be cached, and the dense LU costs ``O(N**3)`` time and ``O(N**2)`` memory where the
    band needs ``O(N)``.
    """
    n = a.shape[0]
    for k in range(n):
        last = min(k + _BAND, n - 1)
        pivot = k
        for i in range(k + 1, last + 1):
            if abs(a[i, k - i + _BAND]) > abs(a[pivot, k - pivot + _BAND]):
                pivot = i
        right = min(k + 2 * _BAND, n - 1)
        if pivot != k:
            for c in range(k, right + 1):
                a[k, c - k + _BAND], a[pivot, c - pivot + _BAND] = (
                    a[pivot, c - pivot + _BAND],
                    a[k, c - k + _BAND],
                )
            for c in range(b.shape[1]):
                b[k, c], b[pivot, c] = b[pivot, c], b[k, c]
        diagonal = a[k, _BAND]
        for i in range(k + 1, last + 1):
            f = a[i, k - i + _BAND] / diagonal
            if f != 0.0:
                for c in range(k + 1, right + 1):
                    a[i, c - i + _BAND] -= f * a[k, c - k + _BAND]
                for c in range(b.shape[1]):
                    b[i, c] -= f * b[k, c]
    for k in range(n - 1, -1, -1):
        right = min(k + 2 * _BAND, n - 1)
        for c in range(b.shape[1]):
            acc = b[k, c]
            for j in range(k + 1, right + 1):
                acc -= a[k, j - k + _BAND] * b[j, c]
            b[k, c] = acc / a[k, _BAND]


@njit(cache=True)
def _end_value(end: np.ndarray, order: int, step: float, d: int) -> float:
    """An end condition of ``order`` (1..3) in local span units, as in :func:`build` (the
    power through ``pow``, as numpy takes it)."""
    return end[order - 1, d] * step ** float(order)


@njit(cache=True)
def _construct(
    h: np.ndarray,
    via: np.ndarray,
    boundary: np.ndarray,
    midpoint: bool,
    intervals: np.ndarray,
    duration: np.ndarray,
    knots: np.ndarray,
    ctrl: np.ndarray,
    coeffs: np.ndarray,
    jerk_rms: np.ndarray,
) -> None:
    """:func:`build` for every row of ``h``, written into the output arrays (shapes as in
    :func:`build_batch`), in the same order of operations as the numpy backend."""
    m, n_h = h.shape
    n, dof = via.shape
    n_spans = n + 1
    n_ctrl = n + N_COEFFS
    gauss_x = np.array(_GAUSS_X)
    gauss_w = np.array(_GAUSS_W)
    ders = np.empty((n_spans + 1, N_COEFFS, N_COEFFS))  # per point: order x basis function
    ndu = np.empty((N_COEFFS, N_COEFFS))
    work = np.empty((4, N_COEFFS))
    system = np.empty((n_ctrl, _BAND_WIDTH))  # by diagonals (_solve_banded)
    rhs = np.empty((n_ctrl, dof))
    for c in range(m):
        full = intervals[c]
        if not midpoint:
            full[:] = h[c]
        elif n_h == 1:
            full[:] = h[c, 0] / 3.0
        else:
            full[0] = full[1] = h[c, 0] / 2.0
            full[2:-2] = h[c, 1:-1]
            full[-2] = full[-1] = h[c, -1] / 2.0
        total = 0.0
        kn = knots[c]
        kn[:N_COEFFS] = 0.0
        for s in range(n_spans):
            total = total + full[s]
            if s < n_spans - 1:
                kn[N_COEFFS + s] = total  # normalised below, once the duration is known
        for s in range(n_spans - 1):
            kn[N_COEFFS + s] = kn[N_COEFFS + s] / total
        kn[N_COEFFS + n_spans - 1 :] = 1.0
        duration[c] = total

        # Points: the left end of every span, then u = 1 (the right end of the last span).
        for point in range(n_spans + 1):
            span = DEGREE + point if point < n_spans else DEGREE + n
            u = kn[span] if point < n_spans else kn[DEGREE + n + 1]
            width = kn[span + 1] - kn[span]
            out = ders[point]
            _basis_derivatives_at(kn[span - 4 : span + 6], u, ndu, work, out)
            scale = 1.0
            for k in range(1, DEGREE + 1):
                scale = scale * width
                for j in range(N_COEFFS):
                    out[k, j] = out[k, j] * scale

        # The rows of build: position, then v, a, j at the start; each interior via-point; the
        # last via-point, then v, a, j at the end (columns as in build).
        system[:, :] = 0.0
        r = 0
        for order in range(4):
            for j in range(N_COEFFS):
                system[r, j - r + _BAND] = ders[0, order, j]
            for d in range(dof):
                rhs[r, d] = via[0, d] if order == 0 else _end_value(boundary[0], order, full[0], d)
            r += 1
        for k in range(1, n - 1):
            for j in range(N_COEFFS):
                system[r, k + 1 + j - r + _BAND] = ders[k + 1, 0, j]
            rhs[r] = via[k]
            r += 1
        for order in range(4):
            for j in range(N_COEFFS):
                system[r, n + j - r + _BAND] = ders[n_spans, order, j]
            for d in range(dof):
                rhs[r, d] = (
                    via[n - 1, d] if order == 0 else _end_value(boundary[1], order, full[-1], d)
                )
            r += 1
        _solve_banded(system, rhs)
        ctrl[c] = rhs

        cc = coeffs[c]
        for order in range(N_COEFFS):
            inv_fact = _INV_FACTORIAL[order]
            for s in range(n_spans):
                for d in range(dof):
                    acc = 0.0
                    for j in range(N_COEFFS):
                        acc = acc + ders[s, order, j] * inv_fact * rhs[s + j, d]
                    cc[s, order, d] = acc

        # Exact jerk integral, as in build: a quadratic in x on each span, 3-point Gauss.
        for d in range(dof):
            total_jerk = 0.0
            for s in range(n_spans):
                integral = 0.0
                for g in range(3):
                    x = gauss_x[g]
                    jerk = 6.0 * cc[s, 3, d] + 24.0 * x * cc[s, 4, d] + 60.0 * x * x * cc[s, 5, d]
                    integral = integral + gauss_w[g] * jerk * jerk
                total_jerk = total_jerk + integral * full[s] ** -5.0
            jerk_rms[c, d] = math.sqrt(total_jerk / total)


# ViaPointSpline.sample's default bound: ten million samples of a six-joint arm are 2 GB.
MAX_SAMPLES = 10_000_000


def sample_count(duration: float, dt: float) -> int:
    """How many samples :meth:`ViaPointSpline.sample` takes of ``duration`` s every ``dt`` s
    (the end time included), computed without taking them."""
    count = math.floor(duration / dt + 1e-9)
    return count + 1 + (duration - count * dt > 1e-9 * max(1.0, duration))


def sample_times(duration: float, dt: float, max_samples: int = MAX_SAMPLES) -> np.ndarray:
    """Every ``dt`` seconds from 0 with ``duration`` always the last; :class:`InvalidInput` when
    that is more than ``max_samples`` times (each sample of a trajectory takes ``4 * dof + 1``
    floats)."""
    dt = check_number("dt", dt, 0.0, above=True, unit="seconds")
    needed = sample_count(duration, dt)
    if needed > max_samples:
        raise InvalidInput(
            f"sampling {duration:.6g} s every {dt:.6g} s gives {needed:,} samples, more "
            f"than max_samples = {max_samples:,}"
        )
    count = int(math.floor(duration / dt + 1e-9))
    t = np.arange(count + 1) * dt
    if duration - t[-1] > 1e-9 * max(1.0, duration):
        t = np.append(t, duration)
    t[-1] = duration  # exactly, also when the grid lands within rounding of it
    return t


def evaluation_times(t: object, nu: object, highest: int, duration: float) -> np.ndarray:
    """``t`` as a float array after checking that ``nu`` is a derivative order in
    ``0..highest`` and every time lies in ``[0, duration]`` (:class:`InvalidInput` otherwise:
    a trajectory is not extrapolated)."""
    if not isinstance(nu, (int, np.integer)) or not 0 <= nu <= highest:
        raise InvalidInput(f"nu must be an integer derivative order in 0..{highest}, got {nu!r}")
    t_arr = np.asarray(t, dtype=float)
    if np.any(t_arr < 0) or np.any(t_arr > duration) or not np.all(np.isfinite(t_arr)):
        raise InvalidInput(
            f"t must lie in [0, {duration}] s, got values in [{np.min(t_arr)}, {np.max(t_arr)}]"
        )
    return t_arr


@dataclass(frozen=True)
class TrajectorySamples:
    """A trajectory sampled on a uniform grid: ``t`` ``(k,)`` s, the rest ``(k, dof)`` SI."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


class ViaPointSpline:
    """One quintic via-point trajectory, callable as ``spline(t, nu)``.

    Parameters
    ----------
    via : (n, dof) array_like
        Via-points (rad), ``n >= 2``.
    intervals : (n_h,) array_like
        Decision intervals (s): ``n + 1`` in ``"free"`` mode, ``n - 1`` in ``"midpoint"`` mode.
    mode : {"free", "midpoint"}
    boundary : BoundaryConditions, optional
        End velocity, acceleration and jerk; zero by default.
    """

    def __init__(
        self,
        via: object,
        intervals: object,
        mode: VirtualPoints = "free",
        boundary: BoundaryConditions | None = None,
    ) -> None:
        via_arr = as_float_array("via", via, (None, None))
        if via_arr.shape[0] < 2:
            raise InvalidInput(f"via needs at least 2 via-points (rows), got {via_arr.shape[0]}")
        if mode not in ("free", "midpoint"):
            raise InvalidInput(f"mode must be 'free' or 'midpoint', got {mode!r}")
        n, dof = via_arr.shape
        n_h = n_intervals(n, mode)
        h = as_float_array("intervals", intervals, (n_h,), positive=True)
        self.via = via_arr
        self.mode: VirtualPoints = mode
        self.boundary = boundary if boundary is not None else BoundaryConditions()
        self._boundary = self.boundary.as_array(dof)
        built = build_batch(h[None, :], via_arr, self._boundary, mode)
        self.decision = h
        self.intervals = built.intervals[0]  # (n + 1,) with the virtual points
        self.duration = float(built.duration[0])
        self.times = np.concatenate([[0.0], np.cumsum(self.intervals)])
        self.via_times = np.delete(self.times, [1, n])
        self.coeffs = built.coeffs[0]  # (S, 6, dof) local Taylor coefficients per span
        self.control_points = built.control_points[0]  # (N, dof)
        self.jerk_rms = built.jerk_rms[0]
        self.jerk_objective = float(built.jerk_objective[0])
        knots = built.knots[0] * self.duration
        knots[-N_COEFFS:] = self.duration  # exact end, free of the normalisation round trip
        self.knots = knots
        self._bspline = BSpline(knots, self.control_points, DEGREE, extrapolate=False)

    @property
    def dof(self) -> int:
        return int(self.via.shape[1])

    def __call__(self, t: object, nu: int = 0) -> np.ndarray:
        """Derivative ``nu`` (0..4, or 5 for the piecewise-constant snap rate) at times ``t``.

        Returns ``(len(t), dof)`` (``(dof,)`` for scalar ``t``). Times outside
        ``[0, duration]`` raise rather than extrapolate.
        """
        return self._bspline(evaluation_times(t, nu, DEGREE, self.duration), nu)

    def sample(self, dt: float, max_samples: int = MAX_SAMPLES) -> TrajectorySamples:
        """Samples every ``dt`` seconds from 0, the end time always included; at most
        ``max_samples`` of them (:class:`InvalidInput` beyond: each takes ``4 * dof + 1``
        floats)."""
        t = sample_times(self.duration, dt, max_samples)
        return TrajectorySamples(t, *(self(t, nu) for nu in range(4)))

    def to_bspline(self) -> BSpline:
        """The trajectory as a ``scipy.interpolate.BSpline`` (time in s, ``c`` ``(N, dof)``)."""
        return BSpline(self.knots.copy(), self.control_points.copy(), DEGREE)
