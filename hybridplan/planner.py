"""plan(): the façade that wires inputs -> problem -> swarm -> (refinement) -> front -> result."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

import numpy as np

from ._validation import check_callable
from .config import BoundaryConditions, Limits, PlannerConfig
from .errors import InvalidInput
from .execution.workers import Workers, check_executor, workers
from .inputs import PlanInputs
from .optimize import cmopso
from .optimize.diagnosis import diagnose
from .optimize.front import AssembledFront, PlanStatus, assemble
from .optimize.problem import TrajectoryProblem
from .optimize.refine import Refinement, Refiner, refine_front
from .optimize.shape.front import ShapeFront, ShapeSolve, seconds_text, shape_front
from .result import PlanResult
from .robot import Robot
from .trajectory.spline import batch_bytes


def plan(
    via: object,
    obstacles: Sequence[object] = (),
    *,
    limits: Limits,
    robot: Robot | None = None,
    config: PlannerConfig | None = None,
    boundary: BoundaryConditions | None = None,
    executor: object = None,
    callback: Callable[[cmopso.IterationInfo], None] | None = None,
    refine_callback: Callable[[Refinement], None] | None = None,
    shape_callback: Callable[[ShapeSolve], None] | None = None,
) -> PlanResult:
    """Plan a time-jerk Pareto front through joint-space via-points and select one trajectory.

    Parameters
    ----------
    via : (n, dof) array_like
        Via-points in radians, ``n >= 2``, inside the position limits.
    obstacles : sequence of obstacles
        :mod:`hybridplan.collision.shapes` (``Box``, ``Sphere``, ``Cylinder``, ``Capsule``,
        ``ConvexHull``, ``Union``) in metres, world frame at the robot base. Every returned member
        with ``violation == 0`` keeps a certified clearance above ``config.margin`` over its
        whole motion, measured from the robot's link boxes (:attr:`Robot.links`).
    limits : Limits
        Velocity, acceleration and jerk limits (SI); ``position=None`` takes the robot's joint
        limits.
    robot : Robot, optional
        Defaults to :func:`hybridplan.puma560`.
    config : PlannerConfig, optional
    boundary : BoundaryConditions, optional
        End velocity, acceleration and jerk; zero by default.
    executor : concurrent.futures.Executor or dask.distributed.Client, optional
        Where the swarm's batches are evaluated and the refinement's solves run, owned (and
        shut down) by the caller; by default ``config.workers`` processes started for the run,
        or this process. Give one or the other, not both. The front is the same as serial.
    callback : callable, optional
        Called with a :class:`hybridplan.optimize.cmopso.IterationInfo` after every swarm
        iteration.
    refine_callback : callable, optional
        With refinement on, called with each :class:`hybridplan.optimize.refine.Refinement` as
        its solve ends (progress on long runs: with obstacles a solve takes about a second).
    shape_callback : callable, optional
        With shape freedom, called with each :class:`hybridplan.optimize.shape.ShapeSolve` as it
        ends.

    Returns
    -------
    PlanResult
        ``status`` says whether a feasible member was found (``message`` in words). With
        ``config.refine`` on, ``front`` and ``metrics`` are those after the refinement,
        ``swarm_front``/``swarm_metrics`` those before, and ``refinements`` records every solve.
    """
    start = time.perf_counter()
    config = PlannerConfig() if config is None else config
    if not isinstance(config, PlannerConfig):
        raise InvalidInput(f"config must be a PlannerConfig, got {type(config).__name__}")
    check_callable("callback", callback)
    check_callable("refine_callback", refine_callback)
    check_callable("shape_callback", shape_callback)
    run_on = _executor(config, executor)
    # PlanInputs checks and normalises what plan() accepts (array_like via, robot and boundary
    # None for the defaults, any obstacle sequence); its fields are typed as stored.
    inputs = PlanInputs(via, limits, robot, obstacles, boundary)  # type: ignore[arg-type]
    _check_batch_memory(config, *inputs.via.shape)
    problem = inputs.problem(config)
    setup = time.perf_counter()
    records: tuple[Refinement, ...] = ()
    swarm: AssembledFront | None = None
    with workers(problem, run_on) as pool:
        archive = _swarm(problem, config, pool, callback)
        swarm_done = time.perf_counter()
        assembled = assemble(problem, archive.X, config.selection)
        refined = time.perf_counter()
        if config.refinement is not None:
            swarm = assembled
            X, records = refine_front(
                Refiner(problem, config.refinement),
                assembled.front.intervals,
                assembled.front.objectives,
                assembled.front.violation,
                assembled.selected,
                refine_callback,
                None if pool is None else pool.run_jobs,
            )
            refined = time.perf_counter()
    if swarm is not None:
        # Filtered again, measured again and selected again: refined members can dominate
        # their neighbours, and the anchors widen the front.
        assembled = assemble(problem, X, config.selection)
        accepted = sum(r.accepted for r in records)
        message = f"{assembled.message}; refinement accepted {accepted} of {len(records)} solves"
        assembled = dataclasses.replace(assembled, message=message)
    selected_at = time.perf_counter()
    shaped = None
    if config.shape is not None:
        shaped = shape_front(
            problem, config.shape, assembled.front, shape_callback, config.selection
        )
        assembled = dataclasses.replace(
            assembled,
            status=PlanStatus.OK if np.any(shaped.violation == 0) else assembled.status,
            message=f"paper family: {assembled.message}; {_shape_summary(shaped)}",
        )
    shaped_at = time.perf_counter()
    diagnosis = None
    if assembled.status is not PlanStatus.OK:
        diagnosis = diagnose(
            problem,
            assembled.front,
            assembled.selected,
            assembled.status,
            archive.gave_up,
            (archive.history.archive_size.size - 1, config.swarm.iterations),
            config.shape is not None,
            config.collision_resolution,
        )
        message = f"{assembled.message}; {diagnosis.text()}"
        assembled = dataclasses.replace(assembled, message=message)
    done = time.perf_counter()
    timings = {
        "setup": setup - start,
        "swarm": swarm_done - setup,
        "refinement": refined - swarm_done if records else 0.0,
        "selection": selected_at - refined if records else selected_at - swarm_done,
        "shape": shaped_at - selected_at,
        "total": done - start,
    }
    front, selected = assembled.front, assembled.selected
    return PlanResult(
        status=assembled.status,
        message=assembled.message,
        front=front,
        selected=selected,
        trajectory=(
            problem.spline(front.intervals[selected]) if shaped is None else shaped.trajectory
        ),
        metrics=assembled.metrics,
        history=archive.history,
        timings=timings,
        evaluations=archive.evaluations,
        clearance=float(
            front.clearance[selected] if shaped is None else shaped.clearance[shaped.selected]
        ),
        inputs=inputs,
        config=config,
        problem=problem,
        refinements=records,
        swarm_front=None if swarm is None else swarm.front,
        swarm_metrics=None if swarm is None else swarm.metrics,
        shape=shaped,
        diagnosis=diagnosis,
        selection_met=assembled.selection_met if shaped is None else shaped.selection_met,
    )


def _shape_summary(shaped: ShapeFront) -> str:
    """One clause for the plan's message: both families' minimum times and the selection."""
    text = (
        f"shape freedom: minimum time {seconds_text(shaped.min_time)} (paper family "
        f"{seconds_text(shaped.paper_min_time)}), {len(shaped)} members on the front of both "
        "families"
    )
    if shaped.violation[shaped.selected] == 0:
        T, S2 = shaped.objectives[shaped.selected]
        family = shaped.family[shaped.selected].value
        text += f", selected T = {T:.4g} s, S2 = {S2:.4g} rad/s^3 ({family} family)"
    return text


def _executor(config: PlannerConfig, executor: object) -> object:
    """Where the plan runs: the caller's executor, else ``config.workers`` processes, else
    ``None`` (this process)."""
    if executor is None:
        return config.workers
    if isinstance(executor, (int, np.integer)) and not isinstance(executor, bool):
        raise InvalidInput(
            f"executor must be a concurrent.futures.Executor or a dask.distributed.Client, got "
            f"{executor!r}; a number of worker processes goes in PlannerConfig(workers=...)"
        )
    check_executor(executor)
    if config.workers is not None:
        raise InvalidInput(
            f"both config.workers = {config.workers} and an executor were given: the executor "
            "already says where the plan runs; drop one of them"
        )
    return executor


# What one swarm batch may take: far beyond it a run exhausts an ordinary machine's memory.
MAX_BATCH_BYTES = 4 * 2**30


def _check_batch_memory(config: PlannerConfig, n_via: int, dof: int) -> None:
    """:class:`InvalidInput` when the swarm's batch of splines would not fit."""
    need = batch_bytes(config.swarm.size, n_via, dof)
    if need > MAX_BATCH_BYTES:
        raise InvalidInput(
            f"a swarm of {config.swarm.size} candidates through {n_via} via-points needs about "
            f"{need / 2**30:.1f} GiB for each batch of splines (at most "
            f"{MAX_BATCH_BYTES / 2**30:.0f} GiB): lower swarm.size or use fewer via-points"
        )


def _swarm(
    problem: TrajectoryProblem,
    config: PlannerConfig,
    pool: Workers | None,
    callback: Callable[[cmopso.IterationInfo], None] | None,
) -> cmopso.Archive:
    """The swarm stage: CMOPSO over the problem's interval box, seeded by ``config.seed``.

    With shape freedom on, the swarm never gives up early: where the paper family finds
    nothing, its least violating members are where the jerk-step family's repairs start, and
    they come closer to clearing with every iteration (on the mid-segment blocked scene a
    repair from the tenth iteration's fails, from the fiftieth's it succeeds)."""
    swarm = config.swarm
    if config.shape is not None:
        swarm = dataclasses.replace(swarm, give_up=1.0)
    return cmopso.run(
        problem.evaluate if pool is None else pool.evaluate,
        problem.lower,
        problem.upper,
        swarm,
        np.random.default_rng(config.seed),
        problem.reference_point,
        callback,
        problem.time_scaled_copies if config.swarm.time_scaling else None,
    )
