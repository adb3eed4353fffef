"""Pareto tools: constrained dominance, front quality metrics and fuzzy compromise selection.

All objectives are minimised. A population is described by ``F`` of shape ``(m, k)`` (``m``
members, ``k`` objectives) and ``CV`` of shape ``(m,)``, the non-negative constraint violation
(``0`` means feasible).

References are to Zhang & Shi (2021): constrained dominance is their Definition 2, the spacing
``SP`` is eq. (16), the spread ``Delta`` eq. (17), the Z-type membership eq. (18) and the
normalised total membership used to pick the compromise solution eq. (19).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from .._validation import as_float_array
from ..errors import InvalidInput

__all__ = [
    "FuzzySelection",
    "SpreadResult",
    "dominance_matrix",
    "dominates",
    "dominates_pairwise",
    "front_mask",
    "fuzzy_select",
    "hypervolume_2d",
    "hypervolume_trim",
    "nondominated_mask",
    "relative_gaps",
    "spacing",
    "spread",
    "unique_rows_mask",
    "z_membership",
]


# ----------------------------------------------------------------------------------------------
# validation helpers
# ----------------------------------------------------------------------------------------------


def _objectives(F: object, name: str = "F", k: int | None = None) -> np.ndarray:
    arr = as_float_array(name, F, (None, k))
    if arr.shape[1] == 0:
        raise InvalidInput(
            f"{name} must have at least one objective column but has shape {arr.shape}"
        )
    return arr


def _violation(CV: object, m: int, name: str = "CV", f_name: str = "F") -> np.ndarray:
    cv = as_float_array(name, CV, (None,))
    if cv.shape[0] != m:
        raise InvalidInput(
            f"{name} must have shape ({m},) to match {f_name} with {m} members but has shape "
            f"{cv.shape}"
        )
    if np.any(cv < 0):
        bad = int(np.argmax(cv < 0))
        raise InvalidInput(f"{name} must be >= 0 (0 = feasible), but entry {bad} is {cv[bad]}")
    return cv


def _population(F: object, CV: object) -> tuple[np.ndarray, np.ndarray]:
    f = _objectives(F)
    return f, _violation(CV, f.shape[0])


def _scaled(
    F: np.ndarray, ideal: object, nadir: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``(F_scaled, ideal, scale)`` with ``F_scaled = (F - ideal) / scale``.

    ``scale`` is ``nadir - ideal`` with zero entries replaced by 1 (a constant objective is left
    unscaled rather than divided by zero).
    """
    k = F.shape[1]
    if F.shape[0] == 0 and (ideal is None or nadir is None):
        # Nothing to scale and no column extremes to take; any value works.
        lo, hi = np.zeros(k), np.ones(k)
    else:
        lo = F.min(axis=0) if ideal is None else as_float_array("ideal", ideal, (k,))
        hi = F.max(axis=0) if nadir is None else as_float_array("nadir", nadir, (k,))
    if np.any(hi < lo):
        bad = int(np.argmax(hi < lo))
        raise InvalidInput(
            f"nadir must be >= ideal in every objective, but in objective {bad} nadir is "
            f"{hi[bad]} and ideal is {lo[bad]}"
        )
    scale = np.where(hi > lo, hi - lo, 1.0)
    return (F - lo) / scale, lo, scale


def _sort_front_2d(F: np.ndarray) -> np.ndarray:
    """Order of a 2-objective front by f1, ties broken by f2 (``np.lexsort`` keys are reversed)."""
    return np.lexsort((F[:, 1], F[:, 0]))


def _gaps_2d(front: np.ndarray) -> np.ndarray:
    """Euclidean distances between consecutive rows of a sorted ``(m, 2)`` front.

    ``hypot`` rather than ``norm`` so tiny (subnormal) gaps do not underflow to zero.
    """
    step = np.diff(front, axis=0)
    return np.hypot(step[:, 0], step[:, 1])


# ----------------------------------------------------------------------------------------------
# dominance
# ----------------------------------------------------------------------------------------------


def dominance_matrix(F: object, CV: object) -> np.ndarray:
    """Pairwise constrained dominance (Zhang & Shi 2021, Definition 2).

    ``x`` dominates ``y`` if ``cv(x) < cv(y)``, or if both are feasible (``cv == 0``) and ``x``
    Pareto-dominates ``y`` (``<=`` in every objective, ``<`` in at least one). Two infeasible
    members with equal violation do not dominate each other, whatever their objectives.

    Parameters
    ----------
    F : (m, k) array_like
        Objective values, minimised.
    CV : (m,) array_like
        Constraint violation, ``>= 0``.

    Returns
    -------
    D : (m, m) ndarray of bool
        ``D[i, j]`` is True iff member ``i`` dominates member ``j``. The diagonal is False.
    """
    f, cv = _population(F, CV)
    return _dominance(f[:, None, :], cv[:, None], f[None, :, :], cv[None, :])


def _dominance(fa: np.ndarray, cva: np.ndarray, fb: np.ndarray, cvb: np.ndarray) -> np.ndarray:
    """Elementwise constrained dominance of ``a`` over ``b`` for broadcastable arrays.

    ``fa``/``fb`` carry the objectives on their last axis. The loop over the (few) objectives
    avoids numpy's slow reductions over a short last axis; this is the swarm's hot path.
    """
    le = np.ones(np.broadcast_shapes(cva.shape, cvb.shape), dtype=bool)
    lt = np.zeros_like(le)
    for i in range(fa.shape[-1]):
        le &= fa[..., i] <= fb[..., i]
        lt |= fa[..., i] < fb[..., i]
    return (cva < cvb) | ((cva == 0) & (cvb == 0) & le & lt)


def dominates_pairwise(Fa: object, CVa: object, Fb: object, CVb: object) -> np.ndarray:
    """``(m,)``: whether ``a[i]`` dominates ``b[i]`` (see :func:`dominance_matrix` for the rule).

    Parameters
    ----------
    Fa, Fb : (m, k) array_like
    CVa, CVb : (m,) array_like
    """
    fa, cva = _population(Fa, CVa)
    fb, cvb = _population(Fb, CVb)
    if fa.shape != fb.shape:
        raise InvalidInput(f"Fa has shape {fa.shape} but Fb has shape {fb.shape}; they must match")
    return _dominance(fa, cva, fb, cvb)


def dominates(f_a: object, cv_a: object, f_b: object, cv_b: object) -> bool:
    """Whether solution ``a`` dominates solution ``b`` under constrained dominance.

    Parameters
    ----------
    f_a, f_b : (k,) array_like
        Objective vectors, minimised.
    cv_a, cv_b : float
        Constraint violations, ``>= 0``.

    Returns
    -------
    bool
        See :func:`dominance_matrix` for the rule.
    """
    fa = as_float_array("f_a", f_a, (None,))
    fb = as_float_array("f_b", f_b, (None,))
    if fa.shape != fb.shape:
        raise InvalidInput(
            f"f_a and f_b must have the same number of objectives, but f_a has shape {fa.shape} "
            f"and f_b has shape {fb.shape}"
        )
    if fa.shape[0] == 0:
        raise InvalidInput("f_a and f_b must have at least one objective but have shape (0,)")
    ca = as_float_array("cv_a", cv_a, ())
    cb = as_float_array("cv_b", cv_b, ())
    for name, c in (("cv_a", ca), ("cv_b", cb)):
        if c < 0:
            raise InvalidInput(f"{name} must be >= 0 (0 = feasible), but is {float(c)}")
    D = dominance_matrix(np.stack([fa, fb]), np.array([ca, cb]))
    return bool(D[0, 1])


@dataclass(frozen=True)
class Rivals:
    """What a batch of ``m`` new swarm candidates competes with (Definition 2): each one's
    particle's personal best, ``personal_F (m, k)`` and ``personal_CV (m,)``, for that place, and
    the repository's members, ``repository_F (r, k)`` and ``repository_CV (r,)``, for a place
    among them.

    Constrained dominance is monotone in the dominated member's violation: a member that
    dominates ``b`` at violation ``v`` dominates it at any larger one (``cv_a < v`` stays true, and
    a feasible ``a`` dominates every infeasible ``b``). So a candidate of which only a lower bound
    ``floor`` on the violation is known is beaten *whatever* its violation when a rival dominates
    it at ``floor`` (:meth:`beaten`), and whatever the violation turns out to be, the swarm
    decides the same: its personal best stays and it does not enter the repository (anything it
    would dominate there, the rival dominates too)."""

    personal_F: np.ndarray
    personal_CV: np.ndarray
    repository_F: np.ndarray
    repository_CV: np.ndarray

    def take(self, index: np.ndarray | slice) -> Rivals:
        """The rivals of the candidates ``index`` (the repository is everyone's)."""
        return Rivals(
            self.personal_F[index], self.personal_CV[index], self.repository_F, self.repository_CV
        )

    def beaten(self, F: np.ndarray, floor: np.ndarray) -> np.ndarray:
        """``(m,)``: whether each candidate (objectives ``F (m, k)``, violation at least ``floor
        (m,)``) is dominated by its personal best and by a repository member whatever its
        violation."""
        return _dominance(self.personal_F, self.personal_CV, F, floor) & self.repository_beats(
            F, floor
        )

    def repository_beats(self, F: np.ndarray, floor: np.ndarray) -> np.ndarray:
        """``(m,)``: whether a repository member dominates each candidate ``F (m, k)`` whatever
        its violation above ``floor (m,)``."""
        beats = _dominance(
            self.repository_F[:, None, :], self.repository_CV[:, None], F[None], floor[None]
        )
        return np.asarray(beats.any(axis=0))


def nondominated_mask(F: object, CV: object) -> np.ndarray:
    """Members not dominated by any other member.

    Exact duplicates (same objectives and violation) are all kept, since no member dominates its
    twin; combine with :func:`unique_rows_mask` to keep one of each.

    Parameters
    ----------
    F : (m, k) array_like
    CV : (m,) array_like

    Returns
    -------
    mask : (m,) ndarray of bool
    """
    return ~np.any(dominance_matrix(F, CV), axis=0)


# Objectives that agree to this relative tolerance are one point of a front: rounding (a few
# hundred ulps of the duration and the jerk), not a trade-off anyone could act on.
FRONT_RTOL = 1e-12


def front_mask(F: object, CV: object, rtol: float = FRONT_RTOL) -> np.ndarray:
    """Members of a front: not dominated (Definition 2), and one of each group equal to rounding.

    :func:`nondominated_mask` keeps two members that differ by rounding only (two solves of the
    same optimum, ``4e-15`` s apart), since neither dominates the other. Here a member ``j`` is
    also dropped when a member ``i`` of the same violation *covers* it to rounding: ``F[i] <=
    F[j] + rtol * max(|F[i]|, |F[j]|)`` in every objective. Among feasible members, a member
    covered by one it does not cover in turn goes; of members covering each other (equal to
    rounding) the first in ``(f1, f2, ...)`` order stays. Infeasible members of equal violation
    never dominate each other (Definition 2), so among them only the equal ones are merged.

    Parameters
    ----------
    F : (m, k) array_like
    CV : (m,) array_like
    rtol : float
        Relative tolerance, ``>= 0``; ``0`` merges exact duplicates only.

    Returns
    -------
    mask : (m,) ndarray of bool
    """
    f, cv = _population(F, CV)
    if not (math.isfinite(rtol) and rtol >= 0):
        raise InvalidInput(f"rtol must be a finite number >= 0, got {rtol!r}")
    keep = ~np.any(_dominance(f[:, None, :], cv[:, None], f[None, :, :], cv[None, :]), axis=0)
    tol = rtol * np.maximum(np.abs(f[:, None, :]), np.abs(f[None, :, :]))
    covers = np.all(f[:, None, :] <= f[None, :, :] + tol, axis=-1)  # covers[i, j]
    covers &= cv[:, None] == cv[None, :]
    np.fill_diagonal(covers, False)
    rank = np.empty(f.shape[0], dtype=int)
    rank[np.lexsort(f.T[::-1])] = np.arange(f.shape[0])
    equal = covers & covers.T & (rank[:, None] < rank[None, :])
    feasible = (cv[:, None] == 0) & (cv[None, :] == 0)
    covered = covers & ~covers.T & feasible
    return keep & ~np.any(equal | covered, axis=0)


def unique_rows_mask(X_or_F: object) -> np.ndarray:
    """Mask keeping the first occurrence of each exactly repeated row.

    Parameters
    ----------
    X_or_F : (m, n) array_like
        Decision vectors or objective vectors, finite.

    Returns
    -------
    mask : (m,) ndarray of bool
        True for the first row of every group of identical rows.
    """
    x = as_float_array("X_or_F", X_or_F, (None, None))
    mask = np.zeros(x.shape[0], dtype=bool)
    if x.shape[0] == 0:
        return mask
    # return_index uses a stable sort, so it reports the first occurrence of each row.
    _, first = np.unique(x, axis=0, return_index=True)
    mask[first] = True
    return mask


# ----------------------------------------------------------------------------------------------
# front quality metrics
# ----------------------------------------------------------------------------------------------


def spacing(
    F: object,
    normalize: bool = False,
    ideal: object | None = None,
    nadir: object | None = None,
) -> float:
    """Spacing ``SP`` of a front, eq. (16) of Zhang & Shi 2021.

    ``SP = sqrt( 1/(|S|-1) * sum_i (dbar - d_i)^2 )`` where ``d_i`` is the Euclidean distance
    from member ``i`` to its nearest other member and ``dbar`` the mean of the ``d_i``.

    Parameters
    ----------
    F : (m, k) array_like
        The front, one member per row.
    normalize : bool
        Scale each objective to ``[0, 1]`` by ``(F - ideal) / (nadir - ideal)`` first. A column
        with ``nadir == ideal`` is left unscaled (divided by 1).
    ideal, nadir : (k,) array_like, optional
        Scaling bounds, defaulting to the column minimum and maximum of ``F``. Only used when
        ``normalize`` is True.

    Returns
    -------
    float
        ``SP >= 0``; 0 for evenly spaced members. ``nan`` when the front has fewer than two
        members (no nearest neighbour exists).
    """
    f = _objectives(F)
    if normalize:
        f, _, _ = _scaled(f, ideal, nadir)
    m = f.shape[0]
    if m < 2:
        return float("nan")
    dist = np.linalg.norm(f[:, None, :] - f[None, :, :], axis=2)
    np.fill_diagonal(dist, np.inf)
    d = dist.min(axis=1)
    return float(np.sqrt(np.sum((d.mean() - d) ** 2) / (m - 1)))


@dataclass(frozen=True)
class SpreadResult:
    """Spread ``Delta`` of a 2-objective front and its boundary terms.

    Attributes
    ----------
    delta : float
        ``Delta`` of eq. (17); 0 for an evenly spaced front without reference. ``nan`` for fewer
        than two members, or when the denominator vanishes (all members coincide, and coincide
        with the reference extremes if any).
    d_first : float
        Distance from the front's min-f1 member to the reference's min-f1 member (0 without
        reference).
    d_last : float
        Distance from the front's min-f2 member to the reference's min-f2 member (0 without
        reference).
    with_reference : bool
        Whether a reference front supplied ``d_first`` and ``d_last``.
    """

    delta: float
    d_first: float
    d_last: float
    with_reference: bool


def spread(
    F: object,
    reference: object | None = None,
    normalize: bool = False,
    ideal: object | None = None,
    nadir: object | None = None,
) -> SpreadResult:
    """Spread ``Delta`` of a 2-objective front, eq. (17) of Zhang & Shi 2021.

    The front is sorted by f1 (ties by f2); ``d_i`` are the ``|S|-1`` Euclidean distances between
    consecutive members and ``dbar`` their mean::

        Delta = (d_f + d_l + sum_i |d_i - dbar|) / (d_f + d_l + (|S| - 1) dbar)

    ``d_f`` (``d_l``) is the distance from the first (last) sorted member to the reference
    front's member with the smallest f1 (f2), or 0 without a reference.

    Parameters
    ----------
    F : (m, 2) array_like
        The front.
    reference : (r, 2) array_like, optional
        A reference (e.g. true) front whose extreme members give ``d_f`` and ``d_l``. Ties in the
        extreme objective are broken by the other objective.
    normalize : bool
        Scale the objectives of ``F`` and ``reference`` alike by ``(F - ideal) / (nadir -
        ideal)``; a column with ``nadir == ideal`` is left unscaled.
    ideal, nadir : (2,) array_like, optional
        Scaling bounds, defaulting to the column minimum and maximum of ``F`` (not of the
        reference).

    Returns
    -------
    SpreadResult
    """
    f = _objectives(F, k=2)
    ref = None if reference is None else _objectives(reference, "reference", k=2)
    if ref is not None and ref.shape[0] == 0:
        raise InvalidInput("reference must have at least one member but has shape (0, 2)")
    if normalize:
        f, lo, width = _scaled(f, ideal, nadir)
        if ref is not None:
            ref = (ref - lo) / width
    with_reference = ref is not None
    m = f.shape[0]
    if m < 2:
        return SpreadResult(float("nan"), float("nan"), float("nan"), with_reference)

    front = f[_sort_front_2d(f)]
    d = _gaps_2d(front)
    dbar = d.mean()
    if ref is not None:
        ref_first = ref[np.lexsort((ref[:, 1], ref[:, 0]))[0]]
        ref_last = ref[np.lexsort((ref[:, 0], ref[:, 1]))[0]]
        d_f = float(np.hypot(*(front[0] - ref_first)))
        d_l = float(np.hypot(*(front[-1] - ref_last)))
    else:
        d_f = d_l = 0.0
    # Delta is scale-free: divide every distance by the largest first, so that tiny (even
    # subnormal) gaps do not underflow in the mean.
    scale = max(float(d.max()), d_f, d_l)
    if scale > 0:
        d, dbar, ends = d / scale, (d / scale).mean(), (d_f + d_l) / scale
    else:
        ends = 0.0
    num = ends + np.sum(np.abs(d - dbar))
    den = ends + (m - 1) * dbar
    delta = float(num / den) if den > 0 else float("nan")
    return SpreadResult(delta, d_f, d_l, with_reference)


def relative_gaps(F: object) -> np.ndarray:
    """Relative deviation of consecutive gaps along a 2-objective front (Fig. 6 of the paper).

    Parameters
    ----------
    F : (m, 2) array_like
        The front; sorted here by f1 (ties by f2).

    Returns
    -------
    gaps : (max(m - 1, 0),) ndarray
        ``(d_i - dbar) / dbar`` for the consecutive Euclidean distances ``d_i``. All ``nan`` when
        every gap is zero (all members coincide).
    """
    f = _objectives(F, k=2)
    if f.shape[0] < 2:
        return np.empty(0)
    front = f[_sort_front_2d(f)]
    d = _gaps_2d(front)
    dbar = d.mean()
    if dbar == 0:
        return np.full(d.shape, np.nan)
    return (d - dbar) / dbar


def hypervolume_2d(F: object, reference: object) -> float:
    """Exact hypervolume of a 2-objective point set, both objectives minimised.

    The area of the union of boxes ``[f1, r1] x [f2, r2]`` over the points of ``F``. Points not
    strictly better than the reference in both objectives contribute nothing; dominated points and
    duplicates are harmless; the input order is irrelevant. Sort-and-sweep, ``O(m log m)``.

    Parameters
    ----------
    F : (m, 2) array_like
    reference : (2,) array_like
        Reference (anti-ideal) point ``(r1, r2)``.

    Returns
    -------
    float
        The dominated area, ``>= 0``.
    """
    f = _objectives(F, k=2)
    r = as_float_array("reference", reference, (2,))
    f = f[np.all(f < r, axis=1)]
    if f.shape[0] == 0:
        return 0.0
    f = f[_sort_front_2d(f)]
    area = 0.0
    best_f2 = r[1]
    # Walking in increasing f1, each point that lowers the best f2 so far adds a horizontal slab
    # of height (best_f2 - f2) reaching from its f1 to r1; any other point is dominated.
    for f1, f2 in f:
        if f2 < best_f2:
            area += (r[0] - f1) * (best_f2 - f2)
            best_f2 = f2
    return float(area)


def hypervolume_trim(F: object, keep: int, reference: object) -> np.ndarray:
    """Indices (sorted) of ``keep`` rows of a 2-objective front ``F`` chosen to keep its
    hypervolume large: the row whose exclusive contribution is least is dropped, one at a time.

    In two objectives a member's exclusive contribution is the box between it and its two
    neighbours along the front (the reference point closes the ends), so each drop changes two
    contributions only. Greedy, so not always the best subset of ``keep`` rows, but each drop
    loses the least area it can. The two ends of the front (least ``f1``, least ``f2``) stay
    while ``keep >= 2``: the end nearest the reference point adds almost no area (the
    smoothest trajectory of a front that runs to the longest duration), yet it sets the front's
    range. Rows that tie in contribution go in order of ``f1``; a row beyond the reference point
    in an objective contributes nothing and goes first, an end too.
    Written here because no dependency of the package provides it (pymoo, a benchmark-only
    dependency, has it for n objectives, approximately).

    Parameters
    ----------
    F : (m, 2) array_like
        Mutually non-dominated points (a repository), both objectives minimised.
    keep : int
        How many to keep, ``1 <= keep``; all of them when ``keep >= m``.
    reference : (2,) array_like
        Reference (anti-ideal) point, as for :func:`hypervolume_2d`.
    """
    f = _objectives(F, k=2)
    r = as_float_array("reference", reference, (2,))
    if isinstance(keep, bool) or not isinstance(keep, (int, np.integer)) or keep < 1:
        raise InvalidInput(f"keep must be an integer >= 1, got {keep!r}")
    m = f.shape[0]
    if keep >= m:
        return np.arange(m)
    order = _sort_front_2d(f)
    f1, f2 = f[order, 0].tolist(), f[order, 1].tolist()
    left, right = list(range(-1, m - 1)), list(range(1, m + 1))

    protect = keep >= 2

    def contribution(i: int) -> float:
        width = (f1[right[i]] if right[i] < m else r[0]) - f1[i]
        height = (f2[left[i]] if left[i] >= 0 else r[1]) - f2[i]
        if width <= 0.0 or height <= 0.0:
            return 0.0
        if protect and (left[i] < 0 or right[i] >= m) and f1[i] < r[0] and f2[i] < r[1]:
            return math.inf  # an end of the front, inside the reference box
        return width * height

    current = [contribution(i) for i in range(m)]
    heap = [(c, i) for i, c in enumerate(current)]
    heapq.heapify(heap)
    alive = np.ones(m, bool)
    for _ in range(m - keep):
        while True:  # entries of rows dropped or re-scored since they were pushed are stale
            c, i = heapq.heappop(heap)
            if alive[i] and c == current[i]:
                break
        alive[i] = False
        a, b = left[i], right[i]
        if a >= 0:
            right[a] = b
        if b < m:
            left[b] = a
        for j in (a, b):
            if 0 <= j < m:
                current[j] = contribution(j)
                heapq.heappush(heap, (current[j], j))
    return np.sort(order[alive])


# ----------------------------------------------------------------------------------------------
# fuzzy compromise selection
# ----------------------------------------------------------------------------------------------


def z_membership(f: object, f_a: object, f_b: object) -> np.ndarray:
    """Z-type membership, eq. (18) of Zhang & Shi 2021, elementwise.

    With ``t = (f - f_a) / (f_b - f_a)``::

        1              for t <= 0
        1 - 2 t^2      for 0 <= t <= 1/2
        2 (t - 1)^2    for 1/2 <= t <= 1
        0              for t >= 1

    The pieces meet continuously (value 1/2 at the midpoint) and the curve is non-increasing.

    Parameters
    ----------
    f : array_like
        Objective values.
    f_a, f_b : array_like
        Lower and upper thresholds, broadcastable against ``f``, with ``f_a <= f_b``. Where
        ``f_a == f_b`` the membership is a step: 1 for ``f <= f_a``, else 0.

    Returns
    -------
    u : ndarray
        Memberships in ``[0, 1]``, of the broadcast shape of the inputs (0-d for scalars).
    """
    x = as_float_array("f", f)
    a = as_float_array("f_a", f_a)
    b = as_float_array("f_b", f_b)
    try:
        x, a, b = np.broadcast_arrays(x, a, b)
    except ValueError:
        raise InvalidInput(
            f"f, f_a and f_b must broadcast together, but have shapes {x.shape}, {a.shape} and "
            f"{b.shape}"
        ) from None
    if np.any(b < a):
        bad = np.argwhere(b < a)[0]
        idx = tuple(int(i) for i in bad)
        raise InvalidInput(f"f_b must be >= f_a, but at {idx} f_a is {a[idx]} and f_b is {b[idx]}")
    width = b - a
    t = (x - a) / np.where(width > 0, width, 1.0)
    smooth = np.where(t <= 0.5, 1.0 - 2.0 * t**2, 2.0 * (t - 1.0) ** 2)
    u = np.where(t <= 0, 1.0, np.where(t >= 1, 0.0, smooth))
    return np.where(width > 0, u, np.where(x <= a, 1.0, 0.0))


@dataclass(frozen=True)
class FuzzySelection:
    """Result of :func:`fuzzy_select`.

    Attributes
    ----------
    index : int
        The selected member: highest normalised membership among the feasible members (lowest
        index on ties), or the least-violating member when none is feasible.
    membership : (m,) ndarray
        Normalised total membership, eq. (19); ``nan`` for infeasible members.
    thresholds : (k, 2) ndarray
        ``(f_a, f_b)`` per objective that were used; ``nan`` when they defaulted and no member is
        feasible.
    success : bool
        False when no member is feasible, or when every feasible member has zero membership.
    message : str
    """

    index: int
    membership: np.ndarray
    thresholds: np.ndarray
    success: bool
    message: str


def fuzzy_select(F: object, CV: object, thresholds: object | None = None) -> FuzzySelection:
    """Pick the compromise solution of a front by fuzzy membership, eqs. (18)-(19).

    For each objective ``i`` the Z-type membership ``u_i = z_membership(F[:, i], f_a_i, f_b_i)``
    is computed; the total ``u = sum_i u_i`` is normalised by its maximum over the feasible
    members and the member with the largest value is chosen. Only feasible members
    (``CV == 0``) are eligible.

    Parameters
    ----------
    F : (m, k) array_like
        Objective values, ``m >= 1``.
    CV : (m,) array_like
        Constraint violation, ``>= 0``.
    thresholds : (k, 2) array_like, optional
        ``(f_a, f_b)`` per objective with ``f_a <= f_b``. Defaults to the minimum and maximum of
        each objective over the feasible members.

    Returns
    -------
    FuzzySelection
        Never None. Without feasible members, ``index`` is the least-violating member (lowest
        index on ties) and ``success`` is False.
    """
    f, cv = _population(F, CV)
    m, k = f.shape
    if m == 0:
        raise InvalidInput(f"F must have at least one member to select from but has shape (0, {k})")
    feasible = cv == 0
    if thresholds is not None:
        thr = as_float_array("thresholds", thresholds, (k, 2))
        if np.any(thr[:, 1] < thr[:, 0]):
            bad = int(np.argmax(thr[:, 1] < thr[:, 0]))
            raise InvalidInput(
                f"thresholds must satisfy f_a <= f_b per objective, but objective {bad} has "
                f"f_a = {thr[bad, 0]} and f_b = {thr[bad, 1]}"
            )
    elif feasible.any():
        thr = np.column_stack([f[feasible].min(axis=0), f[feasible].max(axis=0)])
    else:
        thr = np.full((k, 2), np.nan)

    membership = np.full(m, np.nan)
    if not feasible.any():
        index = int(np.argmin(cv))
        return FuzzySelection(
            index=index,
            membership=membership,
            thresholds=thr,
            success=False,
            message=(
                f"no member is feasible (smallest violation {cv[index]}); returning the "
                f"least-violating member {index}"
            ),
        )

    total = z_membership(f[feasible], thr[:, 0], thr[:, 1]).sum(axis=1)
    best = total.max()
    feasible_idx = np.flatnonzero(feasible)
    if best == 0:
        membership[feasible] = total
        index = int(feasible_idx[0])
        return FuzzySelection(
            index=index,
            membership=membership,
            thresholds=thr,
            success=False,
            message=(
                "every feasible member has zero membership under the given thresholds; "
                f"returning the first feasible member {index}"
            ),
        )
    membership[feasible] = total / best
    # argmax returns the first maximum, i.e. the lowest index on ties.
    index = int(feasible_idx[np.argmax(total)])
    return FuzzySelection(
        index=index,
        membership=membership,
        thresholds=thr,
        success=True,
        message=f"selected feasible member {index} of {int(feasible.sum())} feasible members",
    )
