"""The motion certificate: a lower bound on the clearance over the whole continuous motion.

Paper section 4.1 takes the minimum GJK distance over link-obstacle pairs and over time
(eq. 14). "Over time" means the continuous motion, not only samples. A revolute joint ``j``
turning by ``dq_j`` moves a point at most ``|dq_j|`` times its distance from the joint's axis.
On a stretch of a knot span, in its local coordinate ``u``, no point of link box ``l``
therefore travels farther than ``sum_j V_j A_lj``, with ``V_j`` a bound on ``int |dq_j/du| du``
from the Bernstein coefficients of the derivative's restriction to the stretch and ``A_lj`` a
bound on the box's distance from the axis over the stretch (:func:`link_motion`): a property
of the geometric path, unchanged by time scaling. Distance is 1-Lipschitz in the points'
positions, so between two samples the clearance of box ``l`` is at least
``(d_0 + d_1 - motion_l) / 2``. That bound, minimised over the boxes and intervals, is the
*certified* clearance. Intervals whose bound is inconclusive
are bisected, down to a motion of ``resolution`` metres, so far from the obstacles a few samples
suffice.

The distances at the samples come from a :class:`SampledGeometry` (the collision checker):
bounds from its broad phase settle most intervals, exact GJK distances the rest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit

from .._compiled import kernel_array
from ..errors import InvalidInput
from ..trajectory.polynomial import bernstein_matrix, derivative_coeffs

# The first sampling grid moves the arm at most this many resolutions per interval; finer
# intervals come from bisection only where the certificate needs them.
_FIRST_GRID = 64.0
# ... with at most this many intervals per span. A wildly overshooting spline (a tiny interval
# beside a long one) can have a travel bound of kilometres; a grid proportional to it cost
# thousands of samples per span, while bisection refines only where the bound is inconclusive
# and one sample in collision settles the whole trajectory.
_FIRST_GRID_MAX = 64
# pair_profiles bounds the motion of each span on this many equal pieces.
_PROFILE_PIECES = 16
_BERNSTEIN_4 = bernstein_matrix(4)  # the velocity (in x) of a quintic span is a quartic


@dataclass(frozen=True)
class Fine:
    """Where the certificate resolves further than the geometry's resolution: an interval whose
    bound is below ``below`` (m) is bisected until the arm moves at most ``resolution`` (m) on
    it. The true minimum on an interval lies between its bound and its smaller end sample, at
    most half the motion apart, so the certificate is then within ``resolution / 2`` of the
    true clearance wherever that is below ``below``."""

    below: float = 0.01
    resolution: float = 0.002


# What the jerk-step family's certificates use: within 1 mm of the true clearance below 1 cm.
FINE = Fine()

Frames = tuple[np.ndarray, np.ndarray]


class SampledGeometry(Protocol):
    """What the certificate asks of the geometry (:class:`.checker.CollisionChecker`)."""

    links: tuple
    parts: tuple
    self_pairs: list[tuple[int, int]]
    lever_arms: np.ndarray
    link_lever_arms: np.ndarray
    resolution: float

    def link_frames(self, Q: np.ndarray) -> Frames: ...

    def motion_frames(self, Q: np.ndarray) -> tuple[Frames, np.ndarray]: ...

    def bound_pairs(self, frames: Frames) -> tuple[np.ndarray, np.ndarray]: ...

    def pair_distances(
        self,
        frames: Frames,
        cap: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
        closest_only: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class Profiles:
    """Link-obstacle distances at samples along one trajectory: the span and local coordinate
    ``x`` of each sample ``(k,)``, and ``distance`` ``(k, n_links, n_parts)`` m."""

    span: np.ndarray
    x: np.ndarray
    distance: np.ndarray


@dataclass(frozen=True)
class Clearance:
    """Clearance of a batch of trajectories, ``(m,)`` each.

    ``certified`` is a lower bound on the distance over the whole continuous motion (with
    self-collision on: on the smaller of the obstacle distance and half the self distance);
    ``sampled`` the smallest distance at the samples (exact); ``time`` when it occurs (s);
    ``samples`` how many configurations were checked and ``gjk`` how many GJK calls that took.
    """

    certified: np.ndarray
    sampled: np.ndarray
    time: np.ndarray
    samples: np.ndarray
    gjk: np.ndarray


def clearance(
    geometry: SampledGeometry,
    coeffs: np.ndarray,
    spans: np.ndarray,
    stop_above: float | np.ndarray = np.inf,
    fine: Fine | None = None,
) -> Clearance:
    """Certified clearance of a batch of piecewise-quintic trajectories.

    Parameters
    ----------
    coeffs : (m, S, 6, dof)
        Local Taylor coefficients per span (:func:`hybridplan.trajectory.spline.build_batch`).
    spans : (m, S)
        Span lengths (s), for the reported times only: clearance is a property of the
        geometric path, which uniform time scaling leaves unchanged.
    stop_above : float or (m,)
        An interval is no longer refined once its bound exceeds this (the swarm only needs
        to know that a trajectory clears the margin). ``inf`` refines every interval that
        could hold the minimum down to ``resolution``.
    fine : Fine, optional
        Resolve small clearances further (``None``: the geometry's resolution everywhere).

    The bound of an interval is taken per *group* of pairs that move alike: the pairs of one
    link box with the obstacles (which change at most as fast as that box moves,
    :func:`link_motion`), and each self-collision pair (half its distance: at most the mean of
    its two boxes' motions). A box near the base that passes close to an obstacle is thus
    certified with its own small motion, not the wrist's.
    """
    m, n_spans = coeffs.shape[:2]
    stop_above = np.broadcast_to(np.asarray(stop_above, float), (m,))
    # (m, S): no point of the arm moves farther per span.
    travel = travel_bound(coeffs, geometry.lever_arms)
    count = np.ceil(travel / (_FIRST_GRID * geometry.resolution)).astype(int)
    count = np.clip(count, 1, _FIRST_GRID_MAX)
    # First grid: count + 1 points per span (the span ends are shared, evaluated twice).
    cand = np.repeat(np.repeat(np.arange(m), n_spans), (count + 1).ravel())
    span = np.repeat(np.tile(np.arange(n_spans), m), (count + 1).ravel())
    start = np.concatenate([[0], np.cumsum(count.ravel() + 1)[:-1]])
    step = np.repeat(np.arange(count.size), (count + 1).ravel())
    x = (np.arange(cand.size) - start[step]) / count.ravel()[step]
    # The lower bounds settle most intervals of the first grid; exact distances are computed
    # only at the ends of the others: those whose bound falls below the stop level or below
    # the trajectory's smallest upper bound (where its minimum may lie).
    frames, axis = geometry.motion_frames(positions(coeffs, cand, span, x))
    lower, upper = geometry.bound_pairs(frames)
    groups = _Groups(geometry)
    lb = groups.least(lower)
    cap = np.full(m, np.inf)
    np.minimum.at(cap, cand, upper.min(axis=1, initial=np.inf))
    cap = np.minimum(cap, stop_above)
    same = np.flatnonzero(step[:-1] == step[1:])
    ic, js, x0, x1 = cand[same], span[same], x[same], x[same + 1]
    a0, a1 = axis[same], axis[same + 1]
    motion = groups.motion(coeffs, ic, js, x0, x1, a0, a1)
    loose = _bound(lb[same], lb[same + 1], motion) <= cap[ic]
    needed = np.zeros(x.size, bool)
    needed[same[loose]] = True
    needed[same[loose] + 1] = True
    state = _Search(m)
    dist = lb.copy()
    pick = np.flatnonzero(needed)
    if pick.size:
        sub = (frames[0][pick], frames[1][pick])
        subbounds = (lower[pick], upper[pick])
        # Exact only below the level that could decide the certificate of the two intervals
        # either side (their motion above the trajectory's cap).
        reach = np.zeros(x.size)
        arm = motion.max(axis=1, initial=0.0)
        np.maximum.at(reach, same, arm)
        np.maximum.at(reach, same + 1, arm)
        level = (cap[cand] + reach)[pick]
        dist[pick] = _sample(
            geometry, groups, cand[pick], span[pick], x[pick], level, state, sub, subbounds
        )
    d0, d1 = dist[same], dist[same + 1]
    certified = np.full(m, np.inf)
    best = state.best
    while ic.size:
        bound = _bound(d0, d1, motion)
        # Settled: the bound clears the stop level, cannot beat the best sample (so it does
        # not decide the minimum), or the interval is already as fine as the resolution; or a
        # sample of the trajectory is already below a finite stop level.
        arm = motion.max(axis=1, initial=0.0)  # how far the arm moves on the interval
        fine_enough = arm <= geometry.resolution
        if fine is not None:
            fine_enough &= (bound >= fine.below) | (arm <= fine.resolution)
        settled = (bound > stop_above[ic]) | (bound >= best[ic]) | fine_enough
        settled |= np.isfinite(stop_above[ic]) & (best[ic] <= stop_above[ic])
        np.minimum.at(certified, ic[settled], bound[settled])
        keep = ~settled
        ic, js, x0, x1, d0, d1, a0, a1 = (v[keep] for v in (ic, js, x0, x1, d0, d1, a0, a1))
        if ic.size:
            xm = 0.5 * (x0 + x1)
            mid, am = geometry.motion_frames(positions(coeffs, ic, js, xm))
            dm = _sample(geometry, groups, ic, js, xm, best[ic], state, mid)
            ic, js = np.concatenate([ic, ic]), np.concatenate([js, js])
            x0, x1 = np.concatenate([x0, xm]), np.concatenate([xm, x1])
            d0, d1 = np.concatenate([d0, dm]), np.concatenate([dm, d1])
            a0, a1 = np.concatenate([a0, am]), np.concatenate([am, a1])
            motion = groups.motion(coeffs, ic, js, x0, x1, a0, a1)
    times = np.concatenate([np.zeros((m, 1)), np.cumsum(spans, axis=1)], axis=1)
    rows = np.arange(m)
    when = times[rows, state.span] + state.x * spans[rows, np.minimum(state.span, n_spans - 1)]
    return Clearance(np.minimum(certified, best), best, when, state.samples, state.gjk)


def _bound(d0: np.ndarray, d1: np.ndarray, motion: np.ndarray) -> np.ndarray:
    """The certificate of intervals ``(p,)``: per group of pairs, the smallest distance between
    samples with distances ``d0``, ``d1`` ``(p, G)`` that move at most ``motion`` ``(p, G)``
    apart is at least ``(d0 + d1 - motion) / 2``; the least over the groups."""
    return (0.5 * (d0 + d1 - motion)).min(axis=1, initial=np.inf)


class _Groups:
    """The pairs of :meth:`SampledGeometry.bound_pairs` grouped by how fast they can change:
    one group per link box (its pairs with every obstacle part), then one per self-collision
    pair."""

    def __init__(self, geometry: SampledGeometry) -> None:
        self.n_links, self.n_parts = len(geometry.links), len(geometry.parts)
        self.self_pairs = np.array(geometry.self_pairs, int).reshape(-1, 2)
        self.arms = geometry.link_lever_arms

    def least(self, values: np.ndarray) -> np.ndarray:
        """``(k, G)``: the smallest value of each group, from every pair's ``(k, P)``."""
        split = self.n_links * self.n_parts
        per_link = values[:, :split].reshape(values.shape[0], self.n_links, self.n_parts)
        return np.concatenate([per_link.min(axis=2, initial=np.inf), values[:, split:]], axis=1)

    def motion(
        self,
        coeffs: np.ndarray,
        cand: np.ndarray,
        span: np.ndarray,
        x0: np.ndarray,
        x1: np.ndarray,
        axis0: np.ndarray,
        axis1: np.ndarray,
    ) -> np.ndarray:
        """``(p, G)``: each group's motion on the intervals, from the boxes' (:func:`link_motion`);
        half a self distance changes at most by the mean of its two boxes' motions."""
        links = link_motion(self.arms, coeffs, cand, span, x0, x1, axis0, axis1)
        a, b = self.self_pairs.T
        return np.concatenate([links, 0.5 * (links[:, a] + links[:, b])], axis=1)


def pair_profiles(
    geometry: SampledGeometry, coeffs: np.ndarray, spacing: float, cap: float
) -> Profiles:
    """Every link-obstacle pair's distance at samples of one trajectory's whole motion.

    ``coeffs`` ``(S, 6, dof)`` are the trajectory's span coefficients; consecutive samples
    are at most ``spacing`` metres of arm motion apart (the bound of :func:`clearance`).
    Distances are exact (GJK) where they can be below ``cap`` (m); elsewhere a lower bound
    above ``cap`` stands.
    """
    if not (np.isfinite(spacing) and spacing > 0):
        raise InvalidInput(f"spacing must be a positive distance in metres, got {spacing}")
    coeffs = coeffs[None]
    n_spans = coeffs.shape[1]
    # Each span cut into equal pieces whose motion is bounded per box (link_motion), each piece
    # sampled evenly at the spacing: several times fewer samples than one chain-wide travel
    # bound per span would take for the same guarantee.
    cut = np.linspace(0.0, 1.0, _PROFILE_PIECES + 1)
    span0 = np.repeat(np.arange(n_spans), _PROFILE_PIECES + 1)
    x0 = np.tile(cut, n_spans)
    zero = np.zeros(span0.size, int)
    _, axis = geometry.motion_frames(positions(coeffs, zero, span0, x0))
    same = np.flatnonzero(np.diff(span0) == 0)
    motion = link_motion(
        geometry.link_lever_arms,
        coeffs,
        zero[same],
        span0[same],
        x0[same],
        x0[same + 1],
        axis[same],
        axis[same + 1],
    ).max(axis=1, initial=0.0)
    count = np.maximum(np.ceil(motion / spacing).astype(int), 1)  # per piece
    span = np.repeat(span0[same], count)
    start, width = np.repeat(x0[same], count), np.repeat(x0[same + 1] - x0[same], count)
    step = np.arange(span.size) - np.repeat(np.cumsum(count) - count, count)
    x = start + width * step / np.repeat(count, count)
    span, x = np.append(span, n_spans - 1), np.append(x, 1.0)
    frames = geometry.link_frames(positions(coeffs, np.zeros(span.size, int), span, x))
    value, _ = geometry.pair_distances(frames, np.full(span.size, cap), closest_only=False)
    shape = (span.size, len(geometry.links), len(geometry.parts))
    # Self-collision pairs follow the link-obstacle ones: not wanted here.
    return Profiles(span, x, value[:, : shape[1] * shape[2]].reshape(shape))


def travel_bound(coeffs: np.ndarray, lever_arms: np.ndarray) -> np.ndarray:
    """``(m, S)`` bound on how far any point of the arm moves within each span (m):
    ``sum_j max |dq_j/dx| R_j`` with the derivative bounded by its Bernstein hull.

    It sets the density of the certificate's first grid only. The tighter travel bound of
    :func:`_rate_integral` made that grid about half as dense, and bisection then spent more
    samples than it saved (scene (a) of the paper benchmark: 14-27 % more), so the grid keeps
    the hull's density."""
    local = np.ascontiguousarray(np.moveaxis(coeffs, 2, -1))  # (m, S, dof, 6)
    rate = derivative_coeffs(local, 1) @ _BERNSTEIN_4  # (m, S, dof, 5)
    return np.abs(rate).max(axis=-1) @ lever_arms


def link_motion(
    arms: np.ndarray,
    coeffs: np.ndarray,
    cand: np.ndarray,
    span: np.ndarray,
    x0: np.ndarray,
    x1: np.ndarray,
    axis0: np.ndarray,
    axis1: np.ndarray,
) -> np.ndarray:
    """Bound ``(p, L)`` on the path length of any point of each link box between ``x0`` and
    ``x1`` of a span (so on how far it moves, and on the sum of its moves to and from any point
    between).

    With ``V_j`` a bound on ``int |dq_j/du| du`` over the sub-interval (``u`` in ``[0, 1]``,
    :func:`_rate_integral`), box ``l`` travels at most ``sum_j V_j A_lj``, where ``A_lj`` bounds
    the distance of the box from joint ``j``'s axis on the whole interval: its value at either
    end (``axis0``, ``axis1`` ``(p, L, dof)``, :func:`.kinematics.axis_distances`) grows by at
    most the box's travel relative to joint ``j``'s frame, ``sum_{k>j} V_k R_lk``, and never
    exceeds the configuration-free lever arm ``R_lj`` (``arms (L, dof)``)."""
    out = np.empty(axis0.shape[:2])
    arms, coeffs, x0, x1, axis0, axis1 = map(kernel_array, (arms, coeffs, x0, x1, axis0, axis1))
    cand, span = (kernel_array(v, np.int64) for v in (cand, span))
    _link_motion(arms, coeffs, x0, x1, axis0, axis1, cand, span, _BERNSTEIN_4, out)
    return out


def _rate_integral(
    coeffs: np.ndarray, cand: np.ndarray, span: np.ndarray, x0: np.ndarray, x1: np.ndarray
) -> np.ndarray:
    """``(p, dof)`` bound on ``int_0^1 |dq_j/du| du`` (how far joint ``j`` travels, back and
    forth) between ``x0`` and ``x1`` of a span, ``u`` in ``[0, 1]`` on that sub-interval
    (:func:`_travel`, one interval at a time; :func:`link_motion` runs the same inside its
    compiled loop)."""
    coeffs, x0, x1 = map(kernel_array, (coeffs, x0, x1))
    out = np.empty((x0.size, coeffs.shape[-1]))
    for i in range(x0.size):
        _travel(coeffs[cand[i], span[i]], x0[i], x1[i], _BERNSTEIN_4, out[i])
    return out


@njit(cache=True)
def _travel(c: np.ndarray, x0: float, x1: float, bernstein: np.ndarray, out: np.ndarray) -> None:
    """:func:`_rate_integral` of one interval: ``c`` ``(6, dof)`` the span's coefficients,
    ``bernstein`` the quartic's Bernstein matrix, ``out`` ``(dof,)``.

    With ``b_i`` the Bernstein coefficients of the derivative's restriction (a quartic),
    ``|sum_i b_i B_i(u)| <= sum_i |b_i| B_i(u)`` and every ``B_i`` integrates to 1/5, so the
    mean of ``|b_i|`` bounds the integral. It never exceeds the hull ``max |b_i|`` (a bound on
    the rate), and equals the exact travel ``|q_j(x1) - q_j(x0)|`` wherever the ``b_i`` share a
    sign: on coarse intervals, where the rate varies most, it is the much tighter of the two.
    Compiled (numba), as the other per-interval loops of the certificate: as twenty numpy
    operations over all intervals it and the lever arms of :func:`link_motion` took 0.75 s of a
    scene (c) swarm run, compiled 0.16 s."""
    width = x1 - x0
    a = np.empty(5)
    for j in range(c.shape[1]):
        # dq/dx, then a Taylor shift to x0 (repeated synthetic division) and a scaling to the
        # sub-interval.
        for r in range(5):
            a[r] = (r + 1) * c[r + 1, j]
        for i in range(4):
            for k in range(3, i - 1, -1):
                a[k] += x0 * a[k + 1]
        power = width
        for r in range(5):
            a[r] *= power
            power *= width
        total = 0.0
        for i in range(5):
            b = 0.0
            for r in range(i + 1):  # the matrix is upper triangular
                b += bernstein[r, i] * a[r]
            total += abs(b)
        out[j] = total / 5.0


@njit(cache=True)
def _link_motion(
    arms: np.ndarray,
    coeffs: np.ndarray,
    x0: np.ndarray,
    x1: np.ndarray,
    axis0: np.ndarray,
    axis1: np.ndarray,
    cand: np.ndarray,
    span: np.ndarray,
    bernstein: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`link_motion` into ``out`` ``(p, L)``."""
    n_links, dof = arms.shape
    travel = np.empty(dof)
    for i in range(x0.size):
        _travel(coeffs[cand[i], span[i]], x0[i], x1[i], bernstein, travel)
        for b in range(n_links):
            later = 0.0  # sum over k > j of V_k R_bk, accumulated from the last joint back
            total = 0.0
            for j in range(dof - 1, -1, -1):
                lever = min(min(axis0[i, b, j], axis1[i, b, j]) + later, arms[b, j])
                total += travel[j] * lever
                later += travel[j] * arms[b, j]
            out[i, b] = total


def positions(coeffs: np.ndarray, cand: np.ndarray, span: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Joint positions ``(p, dof)`` of trajectories ``cand`` on spans ``span`` at local
    coordinates ``x`` in ``[0, 1]`` (all ``(p,)``)."""
    out = np.empty((np.shape(x)[0], np.shape(coeffs)[-1]))
    _positions(
        kernel_array(coeffs),
        kernel_array(cand, np.int64),
        kernel_array(span, np.int64),
        kernel_array(x),
        out,
    )
    return out


@njit(cache=True)
def _positions(
    coeffs: np.ndarray, cand: np.ndarray, span: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    """:func:`positions` into ``out`` by Horner's rule, compiled: gathering each point's
    ``(6, dof)`` coefficients into a numpy array cost more than evaluating them."""
    for i in range(x.size):
        c = coeffs[cand[i], span[i]]
        for j in range(c.shape[1]):
            q = c[5, j]
            for r in range(4, -1, -1):
                q = q * x[i] + c[r, j]
            out[i, j] = q


def _sample(
    geometry: SampledGeometry,
    groups: _Groups,
    cand: np.ndarray,
    span: np.ndarray,
    x: np.ndarray,
    cap: np.ndarray,
    state: _Search,
    frames: Frames,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Each group's distance ``(k, G)`` at the points ``(cand, span, x)`` with link ``frames``,
    exact below ``cap (k,)``; records the best sample of each trajectory in ``state``.
    ``bounds`` may be passed when already computed for these frames."""
    value, calls = geometry.pair_distances(frames, cap, bounds)
    per_group = groups.least(value)
    d = per_group.min(axis=1, initial=np.inf)
    np.add.at(state.samples, cand, 1)
    np.add.at(state.gjk, cand, calls)
    order = np.lexsort((d, cand))
    first = order[np.r_[True, cand[order][1:] != cand[order][:-1]]]
    first = first[d[first] < state.best[cand[first]]]
    state.best[cand[first]] = d[first]
    state.span[cand[first]] = span[first]
    state.x[cand[first]] = x[first]
    return per_group


class _Search:
    """Per-trajectory bookkeeping of :meth:`CollisionChecker.clearance`."""

    def __init__(self, m: int) -> None:
        self.best = np.full(m, np.inf)
        self.span = np.zeros(m, int)
        self.x = np.zeros(m)
        self.samples = np.zeros(m, int)
        self.gjk = np.zeros(m, int)
