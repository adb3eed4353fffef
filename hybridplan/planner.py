"""plan(): wires problem -> swarm -> (refinement) -> Pareto tools -> PlanResult."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

import numpy as np

from . import cmopso
from ._validation import as_float_array
from .collision import CollisionChecker
from .config import BoundaryConditions, Limits, PlannerConfig
from .errors import InvalidInput
from .geometry import LinkBox, as_obstacles, puma560_link_boxes
from .parallel import workers
from .pareto import front_mask, fuzzy_select, hypervolume_2d, spacing, spread
from .problem import TrajectoryProblem
from .refine import Refinement, Refiner, refine_front
from .result import Front, Metrics, PlanResult
from .robot import Robot, puma560


def plan(
    via: object,
    obstacles: Sequence[object] = (),
    *,
    limits: Limits,
    robot: Robot | None = None,
    config: PlannerConfig | None = None,
    boundary: BoundaryConditions | None = None,
    callback: Callable[[cmopso.IterationInfo], None] | None = None,
    links: tuple[LinkBox, ...] | None = None,
    refine_callback: Callable[[Refinement], None] | None = None,
) -> PlanResult:
    """Plan a time-jerk Pareto front through joint-space via-points and select one trajectory.

    Parameters
    ----------
    via : (n, dof) array_like
        Via-points in radians, ``n >= 2``, inside the position limits.
    obstacles : sequence of obstacles
        :mod:`hybridplan.geometry` shapes (``Box``, ``Sphere``, ``Cylinder``, ``Capsule``,
        ``ConvexHull``, ``Union``) in metres, world frame at the robot base. Every returned member
        with ``violation == 0`` keeps a certified clearance above ``config.margin`` over its
        whole motion.
    limits : Limits
        Velocity, acceleration and jerk limits (SI); ``position=None`` takes the robot's joint
        limits.
    robot : Robot, optional
        Defaults to :func:`hybridplan.robot.puma560`.
    config : PlannerConfig, optional
    boundary : BoundaryConditions, optional
        End velocity, acceleration and jerk; zero by default.
    callback : callable, optional
        Called with a :class:`hybridplan.cmopso.IterationInfo` after every swarm iteration.
    links : tuple of LinkBox, optional
        Boxes enclosing the robot's links; defaults to the PUMA560's.
    refine_callback : callable, optional
        With refinement on, called with each :class:`hybridplan.refine.Refinement` as its solve
        ends (progress on long runs: with obstacles a solve takes about a second).

    Returns
    -------
    PlanResult
        ``success`` is false, with a message, when no member satisfies every limit. With
        ``config.refine`` on, ``front`` and ``metrics`` are those after the refinement,
        ``swarm_front``/``swarm_metrics`` those before, and ``refinements`` records every solve.
    """
    start = time.perf_counter()
    config = PlannerConfig() if config is None else config
    if not isinstance(config, PlannerConfig):
        raise InvalidInput(f"config must be a PlannerConfig, got {type(config).__name__}")
    robot = puma560() if robot is None else robot
    if not isinstance(limits, Limits):
        raise InvalidInput(f"limits must be a hybridplan.Limits, got {type(limits).__name__}")
    via_arr = as_float_array("via", via, finite=False)  # finiteness is checked by the problem
    if via_arr.ndim != 2 or via_arr.shape[1] != robot.dof:
        raise InvalidInput(
            f"via has shape {via_arr.shape} but the robot {robot.name} has {robot.dof} joints "
            f"(expected (n, {robot.dof}))"
        )
    if limits.position is None:
        limits = limits.with_position(robot.position_limits)
    checker = None
    if as_obstacles(obstacles):  # validated here, split into convex parts by the checker
        if links is None:
            if robot.name != "puma560":
                raise InvalidInput(
                    f"links: the robot {robot.name} has no default link boxes; pass "
                    "links=(LinkBox(...), ...) to plan with obstacles"
                )
            links = puma560_link_boxes()
        checker = CollisionChecker(
            robot, obstacles, links, config.collision_resolution, config.self_collision
        )
    problem = TrajectoryProblem(
        via_arr,
        limits,
        config.interval_bounds,
        config.virtual_points,
        boundary,
        collision=checker,
        margin=config.margin,
    )
    rng = np.random.default_rng(config.seed)
    setup = time.perf_counter()
    with workers(problem, config.parallel) as pool:
        archive = cmopso.run(
            problem.evaluate if pool is None else pool.evaluate,
            problem.lower,
            problem.upper,
            config.swarm,
            rng,
            problem.reference_point,
            callback,
            problem.time_scaled_copies if config.swarm.time_scaling else None,
        )
        swarm_done = time.perf_counter()
        front, selected, metrics, success, message = assemble(problem, archive.X)
        swarm_front, swarm_metrics, records = None, None, ()
        refined = time.perf_counter()
        if config.refinement is not None:
            swarm_front, swarm_metrics = front, metrics
            X, records = refine_front(
                Refiner(problem, config.refinement),
                front.intervals,
                front.objectives,
                front.violation,
                selected,
                refine_callback,
                None if pool is None else pool.run_jobs,
            )
            refined = time.perf_counter()
    if config.refinement is not None:
        # Filtered again, measured again and selected again: refined members can dominate
        # their neighbours, and the anchors widen the front.
        front, selected, metrics, success, message = assemble(problem, X)
        accepted = sum(r.accepted for r in records)
        message += f"; refinement accepted {accepted} of {len(records)} solves"
    done = time.perf_counter()
    timings = {
        "setup": setup - start,
        "swarm": swarm_done - setup,
        "refinement": refined - swarm_done if records else 0.0,
        "selection": done - refined if records else done - swarm_done,
        "total": done - start,
    }
    return PlanResult(
        front=front,
        selected=selected,
        trajectory=problem.spline(front.intervals[selected]),
        metrics=metrics,
        history=archive.history,
        timings=timings,
        success=success,
        message=message,
        evaluations=archive.evaluations,
        seed=config.seed,
        clearance=float(front.clearance[selected]),
        config=_recorded(config),
        refinements=records,
        swarm_front=swarm_front,
        swarm_metrics=swarm_metrics,
    )


def _recorded(config: PlannerConfig) -> PlannerConfig:
    """The configuration a result keeps: a caller's executor or Dask client is a running
    resource, not a setting (the front does not depend on it), and would make the result
    unpicklable; a number of processes is kept."""
    if config.parallel is None or isinstance(config.parallel, (int, np.integer)):
        return config
    return dataclasses.replace(config, parallel=None)


def assemble(problem: TrajectoryProblem, X: np.ndarray) -> tuple[Front, int, Metrics, bool, str]:
    """Sort a member set ``X`` into a :class:`Front` by duration, select and measure.

    The members are evaluated once more, so the returned objectives and violations come from the
    exact evaluator even for candidates that entered the repository through the scaling law.
    """
    final = problem.evaluate(X)
    order = np.lexsort((final.objectives[:, 1], final.objectives[:, 0]))
    # A member can turn out dominated once evaluated exactly (a time-scaled copy right at a
    # limit or at the margin, where rounding decides): filter again under Definition 2, and
    # keep one of members equal to rounding.
    keep = order[front_mask(final.objectives[order], final.violation[order])]
    X, final = X[keep], final.take(keep)
    F, CV = final.objectives, final.violation
    choice = fuzzy_select(F, CV)
    # Both certificates are valid lower bounds; the swarm's may be the larger where its first
    # grid happened to settle an interval early.
    clearance = np.maximum(problem.certified_clearance(X), final.clearance)
    front = Front(X, F, CV, choice.membership, problem.extrema(X), clearance)
    feasible = CV == 0
    Ff = F[feasible]
    ref = problem.reference_point
    if Ff.shape[0]:
        hv = hypervolume_2d(Ff, ref)
        box = (ref[0] - problem.lower.sum()) * ref[1]
        sp_res = spread(Ff)
        sp_norm = spread(Ff, normalize=True)
        metrics = Metrics(
            sp=spacing(Ff),
            sp_normalized=spacing(Ff, normalize=True),
            delta=sp_res.delta,
            delta_normalized=sp_norm.delta,
            delta_with_reference=sp_res.with_reference,
            hypervolume=float(hv),
            hypervolume_normalized=float(hv / box),
            reference_point=ref,
            min_time=float(Ff[:, 0].min()),
            max_time=float(Ff[:, 0].max()),
            min_jerk=float(Ff[:, 1].min()),
            max_jerk=float(Ff[:, 1].max()),
        )
        n_ok = int(feasible.sum())
        message = (
            f"{n_ok} feasible members on the front; selected index {choice.index} "
            f"(T = {F[choice.index, 0]:.4g} s, S2 = {F[choice.index, 1]:.4g} rad/s^3)"
        )
    else:
        nan = float("nan")
        metrics = Metrics(nan, nan, nan, nan, False, 0.0, 0.0, ref, nan, nan, nan, nan)
        colliding = final.collision > 0
        reason = (
            "no collision-free trajectory found"
            if np.all(colliding)
            else "no feasible trajectory found: every member violates a limit or collides"
        )
        message = (
            f"{reason}; the least violating member (cv = {CV[choice.index]:.3g}, certified "
            f"clearance {clearance[choice.index]:.4g} m) is returned as selected, infeasible"
        )
    return front, choice.index, metrics, choice.success, message
