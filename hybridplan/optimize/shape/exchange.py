"""Obstacles in the jerk-step NLP: linearised distances round by round, the certificate decides.

The NLP cannot hold the clearance over the continuous motion, and coal cannot be traced by
CasADi; so each round linearises, at the current motion, the signed distance (penetration depth
where the shapes overlap, so a colliding start is pushed out) of every link-obstacle pair at
:data:`SUBSTEPS` points of every step on which it comes near (and a few steps around), with
coal's distance and its exact gradient
(:func:`hybridplan.collision.gradients.pair_distance_gradients`), and Ipopt solves with those
half-spaces (normals and offsets are parameters of one graph, rebuilt only when the set of near
steps grows). The certificate of the result (:func:`hybridplan.collision.certificate.clearance`
with the problem's :attr:`~hybridplan.optimize.problem.TrajectoryProblem.fine`: within 1 mm of
the true clearance below the margin plus 1 cm) decides; the next round
linearises at the new motion and, where the certificate falls short of the margin although every
linearised point clears, raises the target by the shortfall. A deep collision is pushed out by
at most :data:`PUSH` per round (a linearisation holds near its point only), and an attempt that
stops getting clearer is given up early.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...collision.certificate import positions
from ...collision.gradients import pair_distance_gradients
from ...trajectory.steps import JerkStepTrajectory
from ..problem import TrajectoryProblem
from .program import DistanceRows, Objective, StepProgram, StepSolve

# Linearised points per step (at these local coordinates) for every near pair.
SUBSTEPS = (0.0, 0.25, 0.5, 0.75)
_SAMPLES_PER_RESOLUTION = 4
# A pair is near when its distance along the motion comes below the target plus this (m).
_NEAR = 0.05
# Steps either side of a near one that are constrained too (the path moves between solves).
_SPREAD = 6
# The most a round asks a row's distance to grow (m).
PUSH = 0.02
# The first target sits this many collision resolutions above the margin.
_CLEARANCE_BACKOFF = 0.1
MAX_ROUNDS = 12
# An attempt whose best certified clearance grew less than _STALL_GAIN (m) in the last
# _STALL_ROUNDS rounds while still short of the margin is given up.
_STALL_ROUNDS = 4
_STALL_GAIN = 0.001


@dataclass(frozen=True)
class Attempt:
    """A solve with obstacles: the last :class:`StepSolve`, the certified ``clearance`` of its
    motion (m; ``inf`` without obstacles, ``nan`` without a motion), whether it is feasible
    (limits and clearance), the rounds it took and their wall seconds in all."""

    solve: StepSolve
    clearance: float
    feasible: bool
    rounds: int
    seconds: float


class StepExchange:
    """Solves of one :class:`StepProgram` that also keep the arm clear of ``problem``'s
    obstacles by its margin."""

    def __init__(self, program: StepProgram, problem: TrajectoryProblem) -> None:
        self.program = program
        self.checker = problem.collision
        self.margin = problem.margin
        self.fine = problem.fine
        # (link, obstacle part, step) constrained, and the pair of every row.
        self._near_steps: set[tuple[int, int, int]] = set()
        self._row_pairs: list[tuple[int, int]] = []
        self._rows: DistanceRows | None = None
        self._last_distances: (
            tuple[DistanceRows, JerkStepTrajectory, tuple[np.ndarray, np.ndarray, np.ndarray]]
            | None
        ) = None
        if self.checker is not None:
            self.target = self.margin + _CLEARANCE_BACKOFF * self.checker.resolution

    def certify(self, motion: JerkStepTrajectory) -> float:
        """The certified clearance of ``motion`` (m), fine near the obstacles."""
        if self.checker is None:
            return float("inf")
        found = self.checker.clearance(motion.coeffs[None], motion.spans[None], fine=self.fine)
        return float(found.certified[0])

    def solve(self, x0: np.ndarray, objective: Objective, budget: float | None = None) -> Attempt:
        """Minimise ``objective`` from ``x0`` (the time within ``budget`` for the jerk), clear of
        the obstacles."""
        program = self.program
        if self.checker is None:
            plain = program.solve(x0, objective, budget)
            return Attempt(plain, float("inf"), plain.feasible, 1, plain.seconds)
        x, seconds = x0, 0.0
        motion = program.unpack(x0)
        clearance = float("nan")
        out: StepSolve | None = None
        history: list[float] = []
        for round_ in range(1, MAX_ROUNDS + 1):
            self._near(motion)
            out = program.solve(x, objective, budget, self._linearise(motion))
            seconds += out.seconds
            if out.trajectory is None:
                return Attempt(out, float("nan"), False, round_, seconds)
            clearance = self.certify(out.trajectory)
            if out.feasible and clearance >= self.margin:
                return Attempt(out, clearance, True, round_, seconds)
            history.append(clearance)
            if len(history) > _STALL_ROUNDS and (
                max(history[-_STALL_ROUNDS:]) - max(history[:-_STALL_ROUNDS]) < _STALL_GAIN
            ):
                # Still colliding and no longer getting clearer: fail now, not after every round.
                return Attempt(out, clearance, False, round_, seconds)
            motion = program.unpack(out.x)
            if clearance < self.margin and self._linearised_clear(motion):
                # Clear at every linearised point, yet not certified: aim higher.
                resolution = self.checker.resolution
                self.target += (self.margin - clearance) + _CLEARANCE_BACKOFF * resolution
            x = out.x
        assert out is not None
        return Attempt(out, clearance, False, MAX_ROUNDS, seconds)

    def _near(self, motion: JerkStepTrajectory) -> None:
        """When a pair comes within the target plus :data:`_NEAR` along ``motion`` on a step not
        yet constrained, add that step with :data:`_SPREAD` steps either side and rebuild the
        rows (the spread keeps rebuilds rare as the path moves from solve to solve)."""
        checker = self.checker
        assert checker is not None
        spacing = checker.resolution / _SAMPLES_PER_RESOLUTION
        cap = self.target + _NEAR
        profiles = checker.pair_profiles(motion.coeffs, spacing, cap)
        sample, link, part = np.nonzero(profiles.distance < cap)
        k = self.program.k
        core = set(zip(link.tolist(), part.tolist(), profiles.span[sample].tolist()))
        if core <= self._near_steps:
            return
        for b, o, step in core:
            for near in range(max(step - _SPREAD, 0), min(step + _SPREAD, k - 1) + 1):
                self._near_steps.add((b, o, near))
        ordered = sorted(self._near_steps)
        self._row_pairs = [(b, o) for b, o, _ in ordered for _ in SUBSTEPS]
        step = np.repeat([near for _, _, near in ordered], len(SUBSTEPS))
        x = np.tile(np.array(SUBSTEPS), len(ordered))
        self._rows = DistanceRows(step, x)
        self.program.use_rows(self._rows)

    def _distances(self, motion: JerkStepTrajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Configurations ``(P, dof)``, signed distances ``(P,)`` and gradients ``(P, dof)`` of
        the rows along ``motion``. A round asks twice for the same motion and rows (is it clear
        at the rows; then its linearisation for the next solve): the second time is the
        first's result."""
        assert self._rows is not None and self.checker is not None
        rows = self._rows
        last = self._last_distances
        if last is not None and last[0] is rows and last[1] is motion:
            return last[2]
        Q = positions(motion.coeffs[None], np.zeros(rows.step.size, int), rows.step, rows.x)
        d, grad = pair_distance_gradients(self.checker, Q, self._row_pairs)
        self._last_distances = (rows, motion, (Q, d, grad))
        return Q, d, grad

    def _linearise(self, motion: JerkStepTrajectory) -> tuple[np.ndarray, np.ndarray] | None:
        """Normals and offsets of ``d(q0) + grad . (q - q0) >= goal`` at every row, the goal
        the target, or :data:`PUSH` beyond the row's distance where that is deeper: a
        linearisation holds near its point only, so a deep collision is pushed out over several
        rounds rather than in one step it would not describe."""
        if self._rows is None:
            return None
        Q, d, grad = self._distances(motion)
        goal = np.minimum(self.target, d + PUSH)
        return grad, d - np.einsum("ij,ij->i", grad, Q) - goal

    def _linearised_clear(self, motion: JerkStepTrajectory) -> bool:
        """Whether every row of ``motion`` clears the target (to a micrometre)."""
        if self._rows is None:
            return True
        return bool(self._distances(motion)[1].min() >= self.target - 1e-6)
