"""Refinement of a whole front: every member (or the selected one), two anchors, gap fillers.

The member solves and the anchors are independent jobs (:class:`MemberJob`, :class:`AnchorJob`)
that any job runner may solve (serially here, or on workers, :mod:`hybridplan.execution`); the
gap fillers follow one at a time, each placed by the front the solves before it left.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
from ..pareto import front_mask
from .records import Objective, Refinement, RefineReason, Solution, SolveKind
from .refiner import Refiner
from .starts import scaled_to


def refine_front(
    refiner: Refiner,
    X: np.ndarray,
    F: np.ndarray,
    CV: np.ndarray,
    selected: int,
    callback: Callable[[Refinement], None] | None = None,
    run: RunJobs | None = None,
) -> tuple[np.ndarray, tuple[Refinement, ...]]:
    """Refine the members of a front ``X`` ``(m, n_h)`` (objectives ``F``, violations ``CV``)
    as ``refiner.config`` says: every member or only ``selected``, plus the two anchors.

    Returns the new member set (refined members in place of their originals, then the anchors
    and the gap fillers of ``config.fill_gaps``) and one :class:`Refinement` per solve in that
    order (their ``kind`` tells them apart; a gap filler's ``before`` is the left neighbour of
    its gap). ``callback`` gets each record as it is made.

    The member solves and the anchors do not depend on one another: ``run(refiner, jobs,
    callback)`` solves them (default :func:`run_serially`; :mod:`hybridplan.execution` spreads
    them over workers) and returns their records in the order of ``jobs``. The gap fillers
    follow one at a time here, each placed by the front the solves before it left.
    """
    config = refiner.config
    run = run_serially if run is None else run
    chosen = range(X.shape[0]) if config.members == "all" else [selected]
    # The new member set and its exact objectives and violations, kept up to date from the
    # records (each carries the exact evaluation of what it returns).
    out, out_F, out_CV = X.copy(), F.copy(), CV.copy()
    records: list[Refinement] = []

    def note(record: Refinement, index: int | None = None) -> None:
        nonlocal out, out_F, out_CV
        records.append(record)
        if index is not None:
            out[index], out_F[index], out_CV[index] = (
                record.intervals,
                record.after,
                record.violation_after,
            )
        elif record.accepted:  # an added member
            out = np.vstack([out, record.intervals])
            out_F = np.vstack([out_F, record.after])
            out_CV = np.append(out_CV, record.violation_after)

    jobs: list[Job] = [MemberJob(X[i]) for i in chosen]
    feasible = np.flatnonzero(CV == 0)
    if config.members == "all" and config.anchors and feasible.size:
        by_time = feasible[np.argsort(F[feasible, 0], kind="stable")]
        starts = 1 if refiner.problem.collision is None else _TIME_STARTS_WITH_OBSTACLES
        smoothest = feasible[np.argmin(F[feasible, 1])]
        for index in by_time[:starts]:
            jobs.append(AnchorJob(X[index], F[index], float(CV[index]), "time"))
        jobs.append(AnchorJob(X[smoothest], F[smoothest], float(CV[smoothest]), "jerk"))
    done = run(refiner, jobs, callback)
    for i, record in zip(chosen, done):
        note(record, i)
    for record in done[len(chosen) :]:
        note(record)
    if config.members == "all":
        for _ in range(config.fill_gaps):
            gap = _fill_gap(refiner, out, out_F, out_CV)
            if gap is None:
                break
            note(gap)
            if callback is not None:
                callback(gap)
    return out, tuple(records)


# With obstacles the minimum time has local minima (from the six fastest members of scene (c),
# seed 0, the solves ended between 9.414 and 9.469 s): the fastest anchor is solved from this
# many of the fastest feasible members. Without obstacles one start finds the family's minimum.
_TIME_STARTS_WITH_OBSTACLES = 5


@dataclass(frozen=True)
class MemberJob:
    """Refine the member ``intervals`` ``(n_h,)`` (:meth:`Refiner.refine`)."""

    intervals: np.ndarray


@dataclass(frozen=True)
class AnchorJob:
    """Minimise ``minimise`` alone from the member ``intervals`` (objectives ``objectives``,
    violation ``violation``): a new end of the front if the exact check passes."""

    intervals: np.ndarray
    objectives: np.ndarray
    violation: float
    minimise: Objective


# One solve of refine_front that does not depend on the others.
Job = MemberJob | AnchorJob
RunJobs = Callable[[Refiner, Sequence[Job], Callable[[Refinement], None] | None], list[Refinement]]


def run_job(refiner: Refiner, job: Job) -> Refinement:
    """The :class:`Refinement` of one job of :func:`refine_front`."""
    if isinstance(job, MemberJob):
        return refiner.refine(job.intervals)
    if isinstance(job, AnchorJob):
        return _anchor(refiner, job.intervals, job.objectives, job.violation, job.minimise)
    raise InvalidInput(f"a refinement job is a MemberJob or an AnchorJob, got {job!r}")


def run_serially(
    refiner: Refiner,
    jobs: Sequence[Job],
    callback: Callable[[Refinement], None] | None = None,
) -> list[Refinement]:
    """Solve ``jobs`` one after the other here; ``callback`` gets each record as it is made."""
    done = []
    for job in jobs:
        done.append(run_job(refiner, job))
        if callback is not None:
            callback(done[-1])
    return done


def _fill_gap(refiner: Refiner, X: np.ndarray, F: np.ndarray, CV: np.ndarray) -> Refinement | None:
    """One solve at the middle duration of the widest gap of the feasible front of ``X``
    (objectives ``F``, violations ``CV``): the gap between neighbours ``(T1, J1)``,
    ``(T2, J2)`` leaves ``(T2 - T1)(J1 - J2)`` uncovered. ``None`` when fewer than two feasible
    members exist."""
    start = time.perf_counter()
    problem = refiner.problem
    ok = CV == 0
    keep = np.flatnonzero(ok)[front_mask(F[ok], CV[ok])]
    if keep.size < 2:
        return None
    keep = keep[np.argsort(F[keep, 0])]
    F = F[keep]
    area = np.diff(F[:, 0]) * -np.diff(F[:, 1])
    i = int(np.argmax(area))
    duration = 0.5 * (F[i, 0] + F[i + 1, 0])
    h = X[keep[i]]
    sol = refiner.solve(scaled_to(problem, h, duration), "jerk", float(duration))
    where = f"at T = {duration:.6g} s between members at {F[i, 0]:.6g} and {F[i + 1, 0]:.6g} s"
    return _addition(
        SolveKind.GAP,
        h,
        F[i],
        0.0,
        sol,
        ("jerk", float(duration)),
        f"gap filler {where}",
        f"no gap filler {where}",
        start,
    )


def _anchor(
    refiner: Refiner, h: np.ndarray, before: np.ndarray, violation: float, minimise: Objective
) -> Refinement:
    """One objective alone from the member ``h`` (objectives ``before``, violation
    ``violation``): a new front member if the exact check passes."""
    start = time.perf_counter()
    sol = refiner.solve(h, minimise)
    goal = "fastest" if minimise == "time" else "smoothest"
    return _addition(
        SolveKind.ANCHOR,
        h,
        before,
        violation,
        sol,
        (minimise, math.inf),
        f"{goal} trajectory",
        f"no {goal} anchor",
        start,
    )


def _addition(
    kind: SolveKind,
    source: np.ndarray,
    before: np.ndarray,
    violation_before: float,
    sol: Solution,
    solved: tuple[Objective, float],
    found: str,
    missed: str,
    start: float,
) -> Refinement:
    """The record of a solve that adds a member (an anchor or a gap filler) rather than
    replacing one: accepted when the exact check passes; ``source`` the member it started from,
    ``solved`` the objective minimised and the bound on the other."""
    after = sol.evaluation
    ok = bool(after.violation[0] == 0)
    return Refinement(
        kind=kind,
        intervals=sol.intervals if ok else source,
        before=before,
        after=after.objectives[0] if ok else before,
        violation_before=violation_before,
        violation_after=float(after.violation[0]) if ok else violation_before,
        accepted=ok,
        reason=RefineReason.ADDED if ok else RefineReason.INFEASIBLE_RESULT,
        minimised=solved[0],
        bound=solved[1],
        outcome=sol.outcome,
        status=sol.status,
        iterations=sol.iterations,
        rounds=sol.rounds,
        message=f"{found if ok else missed}: {sol.message}",
        seconds=time.perf_counter() - start,
    )
