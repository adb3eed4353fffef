"""Constrained multi-objective particle swarm (Zhang & Shi 2021, section 4.2).

After Coello, Pulido & Lechuga (2004): an external repository of non-dominated members (under the
constrained dominance of Definition 2), an adaptive hypercube grid over the repository's
objectives that picks leaders from sparse cells and trims the repository from crowded ones (by
default, not in the paper, a feasible repository sheds its least hypervolume contributions
instead: :attr:`SwarmConfig.trim`), the sigmoid inertia of eq. (15) and a mutation whose
probability and reach decay with the iteration.

The update maths are pure functions over arrays (shapes in the docstrings, the random generator
injected); :func:`run` is the loop around them. One evaluation per particle per iteration: the
budget is ``size * (iterations + 1)`` evaluations, the initial swarm included.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config import SwarmConfig
from .pareto import (
    Rivals,
    dominance_matrix,
    dominates_pairwise,
    hypervolume_2d,
    hypervolume_trim,
    unique_rows_mask,
)
from .problem import Evaluation

# Candidates (m, n) to their evaluation; the rivals they compete with (None for the first
# swarm) let an evaluation skip work whose outcome cannot change the swarm's decisions.
EvaluateFn = Callable[[np.ndarray, Rivals | None], Evaluation]
# Extra candidates derived from an evaluated swarm, offered to the repository only: (X, F, CV).
OfferFn = Callable[[np.ndarray, Evaluation], tuple[np.ndarray, np.ndarray, np.ndarray]]


# ---------------------------------------------------------------------------- pure kernels


def velocity_update(
    vel: np.ndarray,
    pos: np.ndarray,
    pbest: np.ndarray,
    leaders: np.ndarray,
    inertia: float,
    cognitive: float,
    social: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """``w*VEL + c_cog*r1*(PBEST - POP) + c_soc*r2*(REP[leader] - POP)``, all ``(m, n)``."""
    r1 = rng.random(pos.shape)
    r2 = rng.random(pos.shape)
    return inertia * vel + cognitive * r1 * (pbest - pos) + social * r2 * (leaders - pos)


def keep_in_bounds(
    pos: np.ndarray, vel: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Clip positions ``(m, n)`` to the box and reflect the velocity of clipped coordinates."""
    out = (pos < lower) | (pos > upper)
    return np.clip(pos, lower, upper), np.where(out, -vel, vel)


def mutation_probability(iteration: int, iterations: int, rate: float) -> float:
    """``(1 - iter / (iterations - 1)) ** (1 / rate)``: 1 at the start, 0 at the last iteration."""
    if iterations <= 1:
        return 0.0
    return float(max(0.0, 1.0 - iteration / (iterations - 1)) ** (1.0 / rate))


def mutate(
    pos: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    probability: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Each particle, with ``probability``, redraws one coordinate within ``+-probability`` of
    the box width around its value (clipped to the box); ``(m, n)`` in and out."""
    # Declared so that numpy's stubs pick the array overloads of the draws below.
    m: int
    n: int
    m, n = pos.shape
    chosen = rng.random(m) < probability
    dims = rng.integers(0, n, size=m)
    draws = rng.random(m)
    out = pos.copy()
    rows = np.flatnonzero(chosen)
    if rows.size:
        d = dims[rows]
        reach = probability * (upper[d] - lower[d])
        lo = np.maximum(pos[rows, d] - reach, lower[d])
        hi = np.minimum(pos[rows, d] + reach, upper[d])
        out[rows, d] = lo + draws[rows] * (hi - lo)
    return out


def grid_cells(F: np.ndarray, divisions: int, inflation: float) -> np.ndarray:
    """Hypercube index of each member ``F (m, k)`` on a grid spanning the members' range,
    inflated by ``inflation`` of the range on both sides; returns ``(m,)`` flat cell ids."""
    lo, hi = F.min(axis=0), F.max(axis=0)
    span = hi - lo
    lo = lo - inflation * span
    width = np.where(span > 0, (1.0 + 2.0 * inflation) * span / divisions, 1.0)
    idx = np.clip(((F - lo) / width).astype(int), 0, divisions - 1)
    return np.ravel_multi_index(tuple(idx.T), (divisions,) * F.shape[1])


def select_leaders(
    cells: np.ndarray, count: int, pressure: float, rng: np.random.Generator
) -> np.ndarray:
    """Roulette over occupied cells with probability ``~ exp(-pressure * members)``, then a
    uniformly drawn member of the chosen cell; returns ``count`` indices into ``cells``."""
    occupied, inverse, members = np.unique(cells, return_inverse=True, return_counts=True)
    weight = np.exp(-pressure * members)
    chosen = rng.choice(occupied.size, size=count, p=weight / weight.sum())
    order = np.argsort(inverse, kind="stable")
    start = np.concatenate([[0], np.cumsum(members)[:-1]])
    offset = (rng.random(count) * members[chosen]).astype(int)
    return order[start[chosen] + offset]


def choose_leaders(
    cells: np.ndarray,
    F: np.ndarray,
    CV: np.ndarray,
    config: SwarmConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    """One leader per particle, ``(config.size,)`` indices into the repository (grid cells
    ``cells``, objectives ``F``, violations ``CV``): :func:`select_leaders`, except that the
    first ``round(config.fast_leaders * config.size)`` particles follow the fastest feasible
    member (not in the paper; none while no member is feasible)."""
    chosen = select_leaders(cells, config.size, config.leader_pressure, rng)
    fast = round(config.fast_leaders * config.size)
    feasible = np.flatnonzero(CV == 0)
    if fast and feasible.size:
        chosen[:fast] = feasible[np.argmin(F[feasible, 0])]
    return chosen


def trim(cells: np.ndarray, keep: int, pressure: float, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``keep`` members to retain: members are removed one by one from a cell drawn
    with probability ``~ exp(pressure * members)`` (crowded cells first)."""
    labels, inverse = np.unique(cells, return_inverse=True)
    counts = np.bincount(inverse, minlength=labels.size)
    # Each cell's members in index order; the occupied cells in the order of their labels.
    order = np.argsort(inverse, kind="stable")
    ends = np.cumsum(counts)
    members = [order[e - n : e].tolist() for e, n in zip(ends, counts, strict=True)]
    alive = np.ones(cells.size, dtype=bool)
    for _ in range(cells.size - keep):
        occupied = np.flatnonzero(counts)
        weight = np.exp(pressure * (counts[occupied] - counts[occupied].max()))  # no overflow
        # rng.choice(occupied.size, p=weight / weight.sum()) spelled out (the same draw): its
        # checks of p cost more than the rest of the step.
        cdf = (weight / weight.sum()).cumsum()
        cdf /= cdf[-1]
        cell = occupied[cdf.searchsorted(rng.random(), side="right")]
        inside = members[cell]
        alive[inside.pop(rng.integers(len(inside)))] = False
        counts[cell] -= 1
    return np.flatnonzero(alive)


def update_personal_best(
    pbest_f: np.ndarray,
    pbest_cv: np.ndarray,
    new_f: np.ndarray,
    new_cv: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """``(m,)`` mask of particles whose personal best moves to the new position: when the new
    one dominates, or, when neither dominates the other, with probability 1/2."""
    new_wins = dominates_pairwise(new_f, new_cv, pbest_f, pbest_cv)
    old_wins = dominates_pairwise(pbest_f, pbest_cv, new_f, new_cv)
    coin = rng.random(new_f.shape[0]) < 0.5
    return new_wins | (~old_wins & coin)


def archive_update(
    X: np.ndarray,
    F: np.ndarray,
    CV: np.ndarray,
    config: SwarmConfig,
    rng: np.random.Generator,
    reference_point: np.ndarray,
) -> np.ndarray:
    """Indices of the new repository among candidates ``(X, F, CV)`` (old repository + swarm):
    non-dominated under Definition 2, duplicates dropped, trimmed to capacity
    (:attr:`SwarmConfig.trim`: by least hypervolume contribution about ``reference_point``
    ``(2,)`` when the members are feasible, else on the grid)."""
    D = dominance_matrix(F, CV)
    idx = np.flatnonzero(~D.any(axis=0))
    idx = idx[unique_rows_mask(X[idx])]
    if idx.size > config.repository:
        # Non-dominated members are all feasible as soon as one is (a feasible member
        # dominates every infeasible one).
        if config.trim == "hypervolume" and CV[idx[0]] == 0:
            idx = idx[hypervolume_trim(F[idx], config.repository, reference_point)]
        else:
            cells = grid_cells(F[idx], config.grid_divisions, config.grid_inflation)
            idx = idx[trim(cells, config.repository, config.deletion_pressure, rng)]
    return idx


# ---------------------------------------------------------------------------- the loop


@dataclass(frozen=True)
class History:
    """Per-iteration record of the swarm, iteration 0 being the initial population.

    ``hypervolume`` is that of the repository's feasible members with respect to
    :attr:`Metrics.reference_point` (0 while none is feasible).
    """

    archive_size: np.ndarray
    feasible_fraction: np.ndarray
    hypervolume: np.ndarray
    evaluations: np.ndarray


@dataclass(frozen=True)
class Archive:
    """The final repository: ``X (r, n)``, ``F (r, 2)``, ``CV (r,)``, plus the history;
    ``gave_up`` when the swarm stopped early with no feasible member
    (:attr:`hybridplan.SwarmConfig.give_up`)."""

    X: np.ndarray
    F: np.ndarray
    CV: np.ndarray
    history: History
    evaluations: int
    gave_up: bool = False


@dataclass(frozen=True)
class IterationInfo:
    """What a progress callback receives after each iteration."""

    iteration: int
    iterations: int
    archive_size: int
    feasible_fraction: float
    hypervolume: float


def run(
    evaluate: EvaluateFn,
    lower: np.ndarray,
    upper: np.ndarray,
    config: SwarmConfig,
    rng: np.random.Generator,
    reference_point: np.ndarray,
    callback: Callable[[IterationInfo], None] | None = None,
    offer: OfferFn | None = None,
) -> Archive:
    """Run CMOPSO on ``evaluate`` over the box ``[lower, upper]`` ``(n,)``.

    ``evaluate(X, rivals)`` gets, from the second swarm on, what its candidates compete with
    (:class:`.pareto.Rivals`: the personal bests and the repository); it may use them only to
    skip work whose outcome cannot change the swarm's decisions
    (:meth:`hybridplan.optimize.problem.TrajectoryProblem.evaluate`).

    ``reference_point`` ``(2,)`` is that of the hypervolume history and of the repository's
    trimming (:attr:`SwarmConfig.trim`). ``offer``, when given,
    derives extra candidates from each evaluated swarm (for the trajectory problem: the
    time-scaled copies of :meth:`hybridplan.optimize.problem.TrajectoryProblem.time_scaled_copies`);
    they compete for the repository but do not fly and do not count as evaluations. After
    ``config.give_up_iteration`` iterations with no feasible repository member the run stops
    (``Archive.gave_up``).
    """

    def candidates(x, ev, *rest):
        parts = [(x, ev.objectives, ev.violation), *rest]
        if offer is not None:
            parts.append(offer(x, ev))
        return tuple(np.concatenate(p) for p in zip(*parts))

    n = lower.shape[0]
    pos = lower + rng.random((config.size, n)) * (upper - lower)
    vel = np.zeros_like(pos)
    ev = evaluate(pos, None)
    pbest, pbest_f, pbest_cv = pos.copy(), ev.objectives.copy(), ev.violation.copy()
    all_x, all_f, all_cv = candidates(pos, ev)
    keep = archive_update(all_x, all_f, all_cv, config, rng, reference_point)
    rep_x, rep_f, rep_cv = all_x[keep], all_f[keep], all_cv[keep]
    sizes, feasible, volumes, evals = [], [], [], []
    count = config.size

    def record(iteration: int, swarm_cv: np.ndarray) -> None:
        ok = rep_cv == 0
        hv = hypervolume_2d(rep_f[ok], reference_point) if ok.any() else 0.0
        sizes.append(rep_x.shape[0])
        feasible.append(float(np.mean(swarm_cv == 0)))
        volumes.append(hv)
        evals.append(count)
        if callback is not None:
            info = IterationInfo(iteration, config.iterations, rep_x.shape[0], feasible[-1], hv)
            callback(info)

    record(0, ev.violation)
    gave_up = False
    for it in range(config.iterations):
        cells = grid_cells(rep_f, config.grid_divisions, config.grid_inflation)
        leaders = rep_x[choose_leaders(cells, rep_f, rep_cv, config, rng)]
        vel = velocity_update(
            vel, pos, pbest, leaders, config.inertia(it), config.cognitive, config.social, rng
        )
        pos, vel = keep_in_bounds(pos + vel, vel, lower, upper)
        pm = mutation_probability(it, config.iterations, config.mutation_rate)
        pos = mutate(pos, lower, upper, pm, rng)
        ev = evaluate(pos, Rivals(pbest_f, pbest_cv, rep_f, rep_cv))
        count += config.size
        moved = update_personal_best(pbest_f, pbest_cv, ev.objectives, ev.violation, rng)
        pbest[moved], pbest_f[moved], pbest_cv[moved] = (
            pos[moved],
            ev.objectives[moved],
            ev.violation[moved],
        )
        all_x, all_f, all_cv = candidates(pos, ev, (rep_x, rep_f, rep_cv))
        keep = archive_update(all_x, all_f, all_cv, config, rng, reference_point)
        rep_x, rep_f, rep_cv = all_x[keep], all_f[keep], all_cv[keep]
        record(it + 1, ev.violation)
        done = it + 1
        if config.give_up_iteration <= done < config.iterations and not np.any(rep_cv == 0):
            gave_up = True
            break

    history = History(
        archive_size=np.array(sizes),
        feasible_fraction=np.array(feasible),
        hypervolume=np.array(volumes),
        evaluations=np.array(evals),
    )
    return Archive(rep_x, rep_f, rep_cv, history, count, gave_up)
