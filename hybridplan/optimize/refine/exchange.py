"""The exchange loop: exact limits and certified clearance in a smooth NLP, round by round.

The largest value of a derivative over a span is not a smooth function of ``h``, but its value
at a local coordinate ``x`` is. Each round imposes the limits at the critical points (span ends
and stationary points, :func:`hybridplan.trajectory.limits.critical_points`) of the current
iterate whose value reaches half its band; at an interior point the value is taken one symbolic
Newton step toward the moving stationary point (:class:`.nlp.EpsilonNLP`), so the constraint
follows the peak to second order. After each solve the exact check of
:meth:`TrajectoryProblem.evaluate` decides, and a failed check starts a round with the new
iterate's critical points. The NLP's limits sit a relative ``1e-8`` inside the true ones so that
Ipopt's tolerance cannot leave the solution outside them.

Obstacles the same way: each round constrains every link-obstacle pair's local minima (in time)
along the current iterate, sampled a quarter of the collision resolution of arm motion apart,
with the points of earlier rounds, to at least a target a little above the margin. The exact
certificate of the result decides; where it falls short of the margin, the next round raises the
target by the shortfall.

With obstacles the working set sees only the pairs near the current path, so a long step can run
into an obstacle it has not seen (on the paper's scene (b) a step of one round went 0.37 m into
one, and ten rounds never got back). There, once an iterate is feasible, each round's step stays
within a trust region around the last accepted iterate, relative to its intervals: a step is
accepted only if its exact check finds it feasible and better, the region grows after an
accepted step and shrinks after a refused one, and the points of refused steps stay in the
working sets. A feasible start can therefore only improve, and a solve that ends inside the
region with nothing gained shows that its round's NLP has no descent direction there. An
infeasible start (a repair) takes every step, without a region, until an iterate is feasible.

Within a region the distances are linearised in the configurations at the round's iterate
(``d0 + g . (q(h) - q0)`` per working-set point, ``g`` coal's exact gradient), so the round is
a smooth NLP of CasADi expressions alone, which an SQP solves (:mod:`.nlp`); a repair's long
steps keep coal inside Ipopt (a callback with its exact Jacobian). The linearisation agrees
with the exact distances in value and gradient at the iterate, so a stationary point there is
one of the exact round too; an accepted step that ends inside the region ends the solve only
where the linearisation is within :data:`_MODEL_TOL` of the exact distances at the new
iterate, else the next round linearises there.
"""

from __future__ import annotations

import math

import numpy as np

from ...collision.gradients import pair_distance_gradients
from ...config import RefineConfig
from ...errors import InvalidInput
from ...trajectory.limits import critical_points
from ...trajectory.polynomial import derivative_coeffs, horner
from ...trajectory.spline import Construction
from ..problem import Evaluation, TrajectoryProblem
from .nlp import DistanceSet, EpsilonNLP, LimitSet, solved
from .records import Objective, Solution, SolveOutcome

# A critical point joins the working set when its value reaches this fraction of its band.
_ACTIVATION = 0.5
# Distance working set: samples every quarter resolution of arm motion, local minima below
# the target plus this band (m) are constrained.
_SAMPLES_PER_RESOLUTION = 4
_DISTANCE_BAND = 0.05
# The first distance target sits this many collision resolutions above the margin; a round
# whose certificate falls short raises it by the shortfall.
_CLEARANCE_BACKOFF = 0.1
# The trust region with obstacles: the first step may change each interval by this fraction of
# it; the fraction grows by _GROW after an accepted step and shrinks by _SHRINK after a refused
# one, and the solve ends when it falls below _TRUST_MIN. Scene (c), refine="all", seeds 0 and 2
# (multistart reference 9.3217 s): the first region 0.05 of before (with _MODEL_TOL 1e-4) ended
# at 9.3521 and 9.3352 s; 0.1 / 0.2 / 0.3 / 0.5 (with 1e-3) at 9.3225 / 9.3246 / 9.3242 / 9.3234
# and 9.3224 / 9.3224 / 9.3363 / 9.3363 s. 0.2 then held on seeds 1, 3 and 4 (9.3252 / 9.3250 /
# 9.3224 s), with 30-40 % fewer rounds and a higher hypervolume on all five (docs/performance.md).
_TRUST_START = 0.2
_GROW = 2.0
_SHRINK = 0.25
_TRUST_MAX = 1.0
_TRUST_MIN = 1e-7
# A feasible iterate's working-set points closer than the target are held at their distance
# (hold 1); when that alone stops Ipopt, one more round lets each close the gap to the margin by
# half (hold 0.5), so that "no descent direction" is not an artefact of the holding.
_HOLD_RELAXED = 0.5
# A feasible iterate's rounds take its distances linearised in the configurations (value and
# exact gradient at each working-set point, no coal call inside Ipopt); an accepted step that
# ends inside the region is a stationary point of the round's exact-distance NLP, and ends the
# solve, only when the linearised distances are within this (m) of coal's at the new iterate.
# Measured on 16 members of scene (c)'s front (seed 0, jerk at each duration, first region
# 0.05): 16.0 s, 103 rounds and a mean jerk gain of 2.08 % with coal inside Ipopt; 9.6 s, 85
# rounds and 2.69 % linearised at 1e-4 (1e-5: 11.4 s, 99 rounds, 2.69 %; no such check: 6.8 s,
# 54 rounds, 2.53 %). With the first region 0.2, on the whole front (refine="all", seed 0): 547
# rounds at 1e-4, 447 at 1e-3, for a median jerk gain of 3.00 and 2.94 %.
_MODEL_TOL = 1e-3


class ExchangeLoop:
    """Solves of one :class:`TrajectoryProblem`: minimise one objective, the other within a
    budget, every limit exact and the clearance certified (the NLP is built on one symbolic
    spline, reused by every solve)."""

    def __init__(self, problem: TrajectoryProblem, config: RefineConfig) -> None:
        self.problem = problem
        self.config = config
        self.nlp = EpsilonNLP(problem, config)

    def solve(
        self,
        h0: object,
        minimise: Objective,
        budget: float = math.inf,
        evaluation: Evaluation | None = None,
    ) -> Solution:
        """Minimise ``"time"`` (S1) or ``"jerk"`` (S2) from ``h0``, the other objective at most
        ``budget`` (``inf``: no bound), with the exact limits enforced by the exchange loop.
        ``evaluation``: the exact evaluation of ``h0`` where the caller has it (with obstacles,
        a certificate saved)."""
        if minimise not in ("time", "jerk"):
            raise InvalidInput(f"minimise must be 'time' or 'jerk', got {minimise!r}")
        problem = self.problem
        start = self.member(h0)
        if problem.collision is not None:
            if evaluation is None:
                evaluation = problem.evaluate(start[None])
            return self._solve_in_region(start, evaluation, minimise, budget)
        status, iterations = "", 0
        candidate = start
        for round_ in range(1, self.config.max_rounds + 1):
            limits = self._limit_set(problem.build(candidate[None]))
            solver, lbg, ubg = self.nlp.build(limits, None, minimise, budget)
            sol = solver(x0=candidate, lbx=problem.lower, ubx=problem.upper, lbg=lbg, ubg=ubg)
            stats = solver.stats()
            status, iterations = str(stats["return_status"]), iterations + stats["iter_count"]
            raw = np.asarray(sol["x"], dtype=float).ravel()
            if not np.all(np.isfinite(raw)):
                message = f"Ipopt returned no usable point ({status}) in round {round_}"
                found = problem.evaluate(candidate[None])
                outcome = SolveOutcome.NO_USABLE_POINT
                return Solution(candidate, found, outcome, status, iterations, round_, message)
            candidate, found = self._within_budget(raw, minimise, budget)
            if found.violation[0] == 0:
                message = f"Ipopt: {status}"
                outcome = SolveOutcome.CONVERGED
                return Solution(candidate, found, outcome, status, iterations, round_, message)
            if not solved(stats):
                return Solution(
                    candidate,
                    found,
                    SolveOutcome.SOLVER_FAILED,
                    status,
                    iterations,
                    round_,
                    f"Ipopt failed ({status}) in round {round_}",
                )
        return Solution(
            candidate,
            found,
            SolveOutcome.ROUNDS_EXHAUSTED,
            status,
            iterations,
            self.config.max_rounds,
            f"the exact check still fails after {self.config.max_rounds} rounds "
            f"(cv = {found.violation[0]:.3g})",
        )

    def _solve_in_region(
        self, start: np.ndarray, evaluation: Evaluation, minimise: Objective, budget: float
    ) -> Solution:
        """:meth:`solve` with obstacles, from ``start`` and its exact ``evaluation``: each step
        within a trust region around the last accepted iterate, accepted only if its exact check
        finds it better (module docstring). Returns the last accepted iterate."""
        problem = self.problem
        assert problem.collision is not None  # only called with obstacles
        target = problem.margin + _CLEARANCE_BACKOFF * problem.collision.resolution
        current, best = start, evaluation
        built, limits, distances = self._working_sets(current, target, None)
        radius, hold, status, iterations = _TRUST_START, 1.0, "", 0
        for round_ in range(1, self.config.max_rounds + 1):
            feasible = bool(best.violation[0] == 0)
            held = self._held(distances, built, target, feasible, hold)
            solver, lbg, ubg = self.nlp.build(limits, held, minimise, budget)
            if feasible:
                low = np.maximum(problem.lower, current * (1.0 - radius))
                high = np.minimum(problem.upper, current * (1.0 + radius))
            else:
                # A repair needs long steps (out of a collision 0.3 m deep on scene (a)): no
                # region until an iterate is feasible, and every step taken.
                low, high = problem.lower, problem.upper
            sol = solver(x0=current, lbx=low, ubx=high, lbg=lbg, ubg=ubg)
            stats = solver.stats()
            status, iterations = str(stats["return_status"]), iterations + stats["iter_count"]
            done = solved(stats)
            raw = np.asarray(sol["x"], dtype=float).ravel()
            if not np.all(np.isfinite(raw)):
                message = f"Ipopt returned no usable point ({status}) in round {round_}"
                outcome = SolveOutcome.NO_USABLE_POINT
                return Solution(current, best, outcome, status, iterations, round_, message)
            candidate, found = self._within_budget(raw, minimise, budget)
            # Inside the region: no bound of the region holds the step back, so Ipopt's point is
            # a stationary point of the round's NLP itself.
            inside = bool(np.all((raw > low + 1e-9 * current) | (low == problem.lower)))
            inside &= bool(np.all((raw < high - 1e-9 * current) | (high == problem.upper)))
            if not feasible:
                current, best = candidate, found
                if found.violation[0] > 0 and not done:
                    message = f"Ipopt failed ({status}) in round {round_}"
                    outcome = SolveOutcome.SOLVER_FAILED
                    return Solution(current, best, outcome, status, iterations, round_, message)
                target = self._raised(target, found)
                built, limits, distances = self._working_sets(current, target, distances)
                continue
            if _better(found, best, minimise, budget):
                current, best, hold = candidate, found, 1.0
                radius = min(_TRUST_MAX, radius * _GROW)
                built, limits, distances = self._working_sets(current, target, distances)
                if inside and done and self._model_error(held, built) <= _MODEL_TOL:
                    message = f"Ipopt: {status}; {round_} rounds"
                    outcome = SolveOutcome.CONVERGED
                    return Solution(current, best, outcome, status, iterations, round_, message)
                continue
            if found.violation[0] == 0 and inside and done:
                # Feasible but no better, from a step the region did not hold back: the
                # round's NLP has no descent direction at the current iterate, unless the
                # points held at their own distance are what stops it.
                if held is not None and hold == 1.0 and np.any(held.bound < target):
                    hold = _HOLD_RELAXED
                    continue
                message = f"Ipopt: {status}; no descent direction found in round {round_}"
                outcome = SolveOutcome.CONVERGED
                return Solution(current, best, outcome, status, iterations, round_, message)
            radius *= _SHRINK
            target = self._raised(target, found)
            # The refused step's critical points and close pairs join the working sets.
            refused = problem.build(candidate[None])
            limits = _union(limits, self._limit_set(refused))
            distances = self._distance_set(refused, target, distances)
            if radius < _TRUST_MIN:
                break
        outcome = SolveOutcome.STALLED if best.violation[0] == 0 else SolveOutcome.ROUNDS_EXHAUSTED
        message = (
            f"stopped after {round_} rounds with a feasible iterate (trust region {radius:.3g})"
            if best.violation[0] == 0
            else f"the exact check still fails after {round_} rounds (cv = {best.violation[0]:.3g})"
        )
        return Solution(current, best, outcome, status, iterations, round_, message)

    def _working_sets(
        self, h: np.ndarray, target: float, previous: DistanceSet | None
    ) -> tuple[Construction, LimitSet, DistanceSet | None]:
        """The spline of the iterate ``h``, its limit working set and its distance working set
        (with the points of ``previous``)."""
        built = self.problem.build(h[None])
        return built, self._limit_set(built), self._distance_set(built, target, previous)

    def _model_error(self, held: DistanceSet | None, built: Construction) -> float:
        """The largest error (m) of a round's linearised distances at the iterate ``built``
        (0 without linearised rows)."""
        if held is None or held.gradient is None or held.at is None or held.value is None:
            return 0.0
        checker = self.problem.collision
        assert checker is not None
        Q = _configurations(built, held)
        exact = checker.pair_batch(Q, held.pairs)[0]
        model = held.value + np.sum(held.gradient * (Q - held.at), axis=1)
        return float(np.max(np.abs(exact - model), initial=0.0))

    def _raised(self, target: float, found: Evaluation) -> float:
        """The distance target after a step whose exact check is ``found``: where the step
        cleared the constrained points but its certificate fell short of the margin, raised by
        the shortfall (and the back-off once more)."""
        problem = self.problem
        assert problem.collision is not None  # only called with obstacles
        resolution = problem.collision.resolution
        if found.collision[0] > 0 and found.clearance[0] > target - resolution:
            return target + problem.margin - found.clearance[0] + _CLEARANCE_BACKOFF * resolution
        return target

    def member(self, h: object) -> np.ndarray:
        """One decision vector ``h`` checked and clipped to the interval bounds (within
        rounding of them), or :class:`InvalidInput`."""
        problem = self.problem
        arr = np.asarray(h, dtype=float)
        if arr.shape != (problem.n_var,):
            raise InvalidInput(
                f"h must be one decision vector of shape ({problem.n_var},), got shape {arr.shape}"
            )
        arr = problem.check_candidates(arr[None])[0]
        slack = 1e-12 * problem.upper
        if np.any(arr < problem.lower - slack) or np.any(arr > problem.upper + slack):
            raise InvalidInput(
                f"h = {arr} s leaves the interval bounds [{problem.lower[0]}, {problem.upper[0]}]"
            )
        return np.clip(arr, problem.lower, problem.upper)

    def _within_budget(
        self, h: np.ndarray, minimise: Objective, budget: float
    ) -> tuple[np.ndarray, Evaluation]:
        """Clip to the interval bounds and remove a budget overshoot of rounding size by uniform
        time scaling (``S1 -> c S1``, ``S2 -> c**-3 S2``), which the limit back-off absorbs.
        Returns the candidate and its exact evaluation."""
        problem = self.problem
        h = np.clip(h, problem.lower, problem.upper)
        found = problem.evaluate(h[None])
        F = found.objectives[0]
        if minimise == "jerk" and F[0] > budget:
            scaled = h * (budget / F[0]) * (1.0 - 1e-15)
        elif minimise == "time" and F[1] > budget:
            scaled = h * (F[1] / budget) ** (1.0 / 3.0) * (1.0 + 1e-15)
        else:
            return h, found
        if not np.all((scaled >= problem.lower) & (scaled <= problem.upper)):
            return h, found
        return scaled, problem.evaluate(scaled[None])

    def _limit_set(self, built: Construction) -> LimitSet:
        """The critical points of one iterate (its spline ``built``, a batch of one) whose value
        reaches :data:`_ACTIVATION` of the band."""
        problem = self.problem
        local = np.moveaxis(built.coeffs[0], 1, -1)  # (S, dof, 6)
        spans = built.intervals[0]
        n_spans = spans.shape[0]
        found: list[tuple[np.ndarray, ...]] = []
        for order, x in enumerate(p[0] for p in critical_points(built.coeffs)):  # (S, dof, K)
            poly = derivative_coeffs(local, order) / spans[:, None, None] ** order
            value = horner(poly, x)
            level = np.abs(value - problem.band_mid[order][None, :, None])
            level /= problem.band_scale[order][None, :, None]
            # A missing root stands in as its piece's left end: keep only the span ends and
            # true stationary points, each once.
            slope_poly = derivative_coeffs(local, order + 1)
            slope = horner(slope_poly, x)
            scale = np.abs(slope_poly).sum(axis=-1, keepdims=True)
            stationary = (np.abs(slope) <= 1e-8 * scale) | (x == 0.0) | (x == 1.0)
            bend = horner(derivative_coeffs(local, order + 2), x)
            same = np.abs(x[..., :, None] - x[..., None, :]) <= 1e-12
            repeat = np.any(np.tril(same, -1), axis=-1)
            s, j, k = np.nonzero((level >= _ACTIVATION) & stationary & ~repeat)
            xs = x[s, j, k]
            # Right ends are the next span's left ends, or the end of the motion (fixed); the
            # start of the motion and the position at the real via-points are fixed too.
            drop = (xs == 1.0) | ((xs == 0.0) & (s == 0))
            if order == 0:
                drop |= (xs == 0.0) & (s >= 2) & (s <= n_spans - 2)
            ok = ~drop
            found.append((s[ok], j[ok], np.full(int(ok.sum()), order), xs[ok], bend[s, j, k][ok]))
        span, joint, order_, x, curvature = (np.concatenate(parts) for parts in zip(*found))
        return LimitSet(span, joint, order_, x, curvature)

    def _distance_set(
        self, built: Construction, target: float, previous: DistanceSet | None
    ) -> DistanceSet | None:
        """Local minima (in time) of every pair's distance along one iterate (its spline
        ``built``) below ``target + band``, with the points of earlier rounds (a step can bring
        the arm close elsewhere)."""
        checker = self.problem.collision
        if checker is None:
            return None
        spacing = checker.resolution / _SAMPLES_PER_RESOLUTION
        profiles = checker.pair_profiles(built.coeffs[0], spacing, target + _DISTANCE_BAND)
        d = profiles.distance  # (k, L, O)
        edge = np.full((1,) + d.shape[1:], np.inf)
        before, after = np.concatenate([edge, d[:-1]]), np.concatenate([d[1:], edge])
        low = (d <= before) & (d <= after) & (d < target + _DISTANCE_BAND)
        sample, link, part = np.nonzero(low)
        points = {
            (int(profiles.span[i]), float(profiles.x[i]), int(b), int(o))
            for i, b, o in zip(sample.tolist(), link.tolist(), part.tolist())
        }
        if previous is not None:
            points |= {
                (int(s), float(x), b, o)
                for s, x, (b, o) in zip(previous.span, previous.x, previous.pairs)
            }
        ordered = sorted(points)
        return DistanceSet(
            np.array([p[0] for p in ordered], int),
            np.array([p[1] for p in ordered]),
            [(p[2], p[3]) for p in ordered],
            np.full(len(ordered), target),
        )

    def _held(
        self,
        distances: DistanceSet | None,
        built: Construction,
        target: float,
        feasible: bool,
        hold: float,
    ) -> DistanceSet | None:
        """The working set's bounds for a round from the current iterate (its spline ``built``):
        the ``target`` where the iterate is infeasible; else the target at points at least that
        far, and ``margin + hold * (d - margin)`` at points closer (``d`` the iterate's own
        distance there), so that a feasible iterate satisfies its round's NLP and Ipopt starts
        from a feasible point. A feasible iterate's set also carries its distances' values and
        exact gradients at the points: its round constrains their linearisation."""
        if distances is None or not distances.pairs or not feasible:
            return distances
        checker = self.problem.collision
        assert checker is not None  # distance sets come only from a checker
        Q = _configurations(built, distances)
        now, gradient = pair_distance_gradients(checker, Q, distances.pairs)
        # Touching shapes can leave GJK without a normal: no descent direction there.
        gradient[~np.all(np.isfinite(gradient), axis=1)] = 0.0
        margin = self.problem.margin
        bound = np.where(now >= target, target, margin + hold * np.maximum(now - margin, 0.0))
        return DistanceSet(distances.span, distances.x, distances.pairs, bound, Q, now, gradient)


def _configurations(built: Construction, points: DistanceSet) -> np.ndarray:
    """``(K, dof)``: the configurations of one iterate (its spline ``built``) at the points of
    ``points``."""
    coeffs = built.coeffs[0][points.span]  # (K, 6, dof)
    powers = points.x[:, None] ** np.arange(coeffs.shape[1])
    return np.einsum("kp,kpd->kd", powers, coeffs)


def _better(found: Evaluation, best: Evaluation, minimise: Objective, budget: float) -> bool:
    """Whether a step to ``found`` is accepted from the feasible iterate ``best`` (exact
    evaluations of one row): feasible, with a lower minimised objective and the other within
    ``budget``."""
    column = 0 if minimise == "time" else 1
    F, F0 = found.objectives[0], best.objectives[0]
    return bool(found.violation[0] == 0 and F[column] < F0[column] and F[1 - column] <= budget)


def _union(first: LimitSet, second: LimitSet) -> LimitSet:
    """The critical points of two iterates as one working set, each (span, joint, order, x)
    once."""
    span, joint, order, x, bend = (
        np.concatenate([a, b])
        for a, b in zip(
            (first.span, first.joint, first.order, first.x, first.curvature),
            (second.span, second.joint, second.order, second.x, second.curvature),
        )
    )
    _, keep = np.unique(np.stack([span, joint, order, x]), axis=1, return_index=True)
    keep.sort()
    return LimitSet(span[keep], joint[keep], order[keep], x[keep], bend[keep])
