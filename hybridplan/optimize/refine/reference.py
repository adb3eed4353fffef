"""A reference front by a deterministic epsilon-constraint sweep, to measure a swarm's front."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ...config import RefineConfig
from ...errors import InvalidInput
from ..pareto import front_mask
from ..problem import TrajectoryProblem
from .records import Solution
from .refiner import Refiner
from .starts import onto_limits, scaled_to, travel_start


@dataclass(frozen=True)
class ReferenceFront:
    """A deterministic epsilon-constraint front: ``intervals`` ``(P, n_h)`` s and
    ``objectives`` ``(P, 2)`` sorted by duration, every member feasible; the first is the
    fastest trajectory of the spline family, the last the smoothest. ``seconds`` wall time."""

    intervals: np.ndarray
    objectives: np.ndarray
    seconds: float

    def __len__(self) -> int:
        return int(self.objectives.shape[0])


def reference_front(
    problem: TrajectoryProblem, points: int = 40, config: RefineConfig | None = None
) -> ReferenceFront:
    """The front by a deterministic epsilon-constraint sweep (no swarm).

    The fastest trajectory comes from Ipopt started at :func:`travel_start` and at uniform
    intervals (both scaled onto the limits), the smoothest from the longest intervals; between
    them ``points - 2`` evenly spaced duration budgets ``T`` each get ``min S2 s.t. S1 <= T``
    from three starts (the previous budget's solution, the fastest and the uniform one, each
    scaled to ``T``); the best feasible result is kept and the set filtered for dominance.
    """
    if not isinstance(points, (int, np.integer)) or isinstance(points, bool) or points < 2:
        raise InvalidInput(f"points must be an integer >= 2, got {points!r}")
    start = time.perf_counter()
    refiner = Refiner(problem, config)
    uniform = onto_limits(problem, np.full(problem.n_var, problem.upper.mean()))
    starts = [travel_start(problem), uniform]
    found_X, found_F = [], []

    def keep(sol: Solution) -> np.ndarray | None:
        if not sol.feasible:
            return None
        found_X.append(sol.intervals)
        found_F.append(sol.evaluation.objectives[0])
        return sol.intervals

    tried = [keep(refiner.solve(h, "time")) for h in starts]
    fast = [h for h in tried if h is not None]
    if not fast:
        raise InvalidInput("reference_front: no feasible fastest trajectory was found")
    fastest = min(fast, key=lambda h: h.sum())
    smoothest = keep(refiner.solve(problem.upper.copy(), "jerk"))
    t_low = fastest.sum()
    t_high = smoothest.sum() if smoothest is not None else problem.upper.sum()
    previous = fastest
    for duration in np.linspace(t_low, t_high, points)[1:-1]:
        best = None
        for h in (previous, fastest, starts[1]):
            sol = refiner.solve(scaled_to(problem, h, duration), "jerk", float(duration))
            if sol.feasible:
                S2 = sol.evaluation.objectives[0, 1]
                if best is None or S2 < best[0]:
                    best = (S2, sol)
        if best is not None:
            kept = keep(best[1])
            assert kept is not None  # best holds a feasible solution
            previous = kept
    X, F = np.array(found_X), np.array(found_F)
    mask = front_mask(F, np.zeros(len(F)))
    X, F = X[mask], F[mask]
    order = np.argsort(F[:, 0])
    return ReferenceFront(X[order], F[order], time.perf_counter() - start)
