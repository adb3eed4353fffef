"""``hybridplan plan`` and ``hybridplan demo``: one scenario planned, its outputs written.

The output folder is checked before planning (:class:`hybridplan.io.outputs.OutputFolder`)
and so is the size of ``trajectory.csv``; the files are staged while the plan runs and move into
place together once every one of them is complete.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from .. import paper, plotting
from ..config import PlannerConfig
from ..errors import InvalidInput, OutputFailed
from ..io import export
from ..io.outputs import OutputFolder
from ..io.scenario import Scenario
from ..optimize.refine import Refinement
from ..optimize.shape import ShapeFront, ShapeSolve
from ..optimize.shape.front import seconds_text
from ..planner import plan
from ..result import PlanResult
from ..robot import puma560
from ..trajectory.spline import n_intervals, sample_count
from .arguments import RunOptions
from .terminal import complain, say

if TYPE_CHECKING:  # only for annotations: the figures import matplotlib when they are made
    from matplotlib.figure import Figure


def demo_scenario() -> Scenario:
    """The paper benchmark (section 5.1) as a scenario: PUMA560, four via-points, Table IV."""
    robot = puma560()
    config = PlannerConfig(interval_bounds=paper.INTERVAL_BOUNDS, refine="all")
    return Scenario(
        name="paper benchmark (Zhang & Shi 2021, section 5.1)",
        robot=robot,
        via=paper.via(),
        limits=paper.limits(),
        obstacles=(),
        config=config,
        units="deg",
        joint_names=robot.joint_names,
        source=None,
    )


class _Progress:
    """Progress bars over the swarm's iterations and the refinement's solves (tqdm, on stderr;
    off with ``--quiet`` and, by tqdm's rule, when stderr is not a terminal)."""

    def __init__(self, config: PlannerConfig, quiet: bool) -> None:
        self._disable = True if quiet else None
        self._swarm = tqdm(
            total=config.swarm.iterations + 1, desc="swarm", unit="it", disable=self._disable
        )
        self._shape_total = None if config.shape is None else config.shape.points + 1
        self._shape: tqdm | None = None
        refine = config.refinement
        # How many members the swarm leaves is known only once it ends: count without a total.
        self._expected = 1 if refine is not None and refine.members == "selected" else None
        self._refine: tqdm | None = None

    def swarm(self, info: object) -> None:
        self._swarm.update(1)

    def refined(self, record: Refinement) -> None:
        if self._refine is None:
            self._swarm.close()
            self._refine = tqdm(
                total=self._expected, desc="refine", unit="solve", disable=self._disable
            )
        self._refine.update(1)

    def shaped(self, record: ShapeSolve) -> None:
        if self._shape is None:
            self._swarm.close()
            if self._refine is not None:
                self._refine.close()
            self._shape = tqdm(
                total=self._shape_total, desc="shape", unit="solve", disable=self._disable
            )
        self._shape.update(1)

    def close(self) -> None:
        self._swarm.close()
        for bar in (self._refine, self._shape):
            if bar is not None:
                bar.close()


def _figures(result: PlanResult, folder: OutputFolder, scenario: Scenario) -> None:
    # Angles in the scenario's unit, a prismatic joint in metres, each joint by its name.
    deg = scenario.units == "deg"
    robot = result.inputs.robot
    items: list[tuple[str, Callable[[], Figure]]] = [
        (
            "front.png",
            (lambda: plotting.plot_refinement(result))
            if result.swarm_front is not None and result.shape is None
            else (lambda: plotting.plot_shape_front(result, deg=deg))
            if result.shape is not None
            else (lambda: plotting.plot_front(result.front, result.selected, deg=deg)),
        ),
        (
            "joints.png",
            lambda: plotting.plot_joint_kinematics(
                result.trajectory,
                result.inputs.limits,
                deg=deg,
                joint_names=scenario.joint_names,
                prismatic=robot.prismatic.tolist(),
            ),
        ),
    ]
    checker = result.problem.collision
    if checker is not None:
        items.append(
            (
                "clearance.png",
                lambda: plotting.plot_clearance(
                    checker,
                    [(result.trajectory, "selected")],
                    result.config.margin,
                    certified=result.clearance,
                ),
            )
        )
        items.append(
            (
                "scene.png",
                lambda: plotting.plot_path_3d(
                    robot, robot.links, [(result.trajectory, "selected")], result.inputs.obstacles
                ),
            )
        )
    for name, make in items:
        plotting.save_figure(make(), folder.file(name))


def _configured(scenario: Scenario, options: RunOptions) -> Scenario:
    """``scenario`` with ``--seed``, ``--no-refine`` and ``--select`` applied to its
    configuration."""
    config = scenario.config
    if options.seed is not None:
        config = dataclasses.replace(config, seed=options.seed)
    if not options.refine:
        config = dataclasses.replace(config, refine="none")
    if options.select is not None:
        config = dataclasses.replace(config, select=options.select)
    return dataclasses.replace(scenario, config=config)


def check_rows(scenario: Scenario, options: RunOptions) -> None:
    """:class:`InvalidInput` when ``trajectory.csv`` could hold more than ``--max-rows`` rows:
    checked before planning, against the longest motion the interval bounds allow."""
    config = scenario.config
    longest = n_intervals(scenario.via.shape[0], config.virtual_points) * config.interval_bounds[1]
    rows = sample_count(longest, 1.0 / options.rate)
    if rows > options.max_rows:
        raise InvalidInput(
            f"--rate {options.rate:g} Hz over the longest motion the interval bounds allow "
            f"({longest:g} s) gives up to {rows:,} rows of trajectory.csv, more than --max-rows "
            f"{options.max_rows:,}: lower the rate or raise --max-rows"
        )


def _plan(scenario: Scenario, quiet: bool) -> PlanResult:
    """Plan ``scenario`` here, with progress bars."""
    progress = _Progress(scenario.config, quiet)
    try:
        return plan(
            **scenario.plan_arguments(),
            callback=progress.swarm,
            refine_callback=progress.refined,
            shape_callback=progress.shaped,
        )
    finally:
        progress.close()


def write_outputs(
    scenario: Scenario,
    result: PlanResult,
    out: Path | OutputFolder,
    rate: float,
    figures: bool = True,
    max_rows: int = export.MAX_CSV_ROWS,
    ros1: bool = False,
    html: bool = False,
) -> list[Path]:
    """Write ``result.json``, ``trajectory.csv`` and ``joint_trajectory.json`` (the ROS
    ``JointTrajectory`` layout, ROS 2 durations unless ``ros1``; both at ``rate`` Hz) and, with
    ``figures``, the PNG plots and, with ``html``, ``animation.html`` (the motion in 3-D,
    :func:`hybridplan.plotting.write_animation`) of a plan of ``scenario`` into the folder
    ``out`` (created if missing), all of them complete or none; return the paths written."""
    folder = out if isinstance(out, OutputFolder) else OutputFolder(out)
    with folder:
        names = scenario.joint_names
        # A prismatic joint's positions are metres in any file: degrees only for all-revolute
        # arms.
        units = "rad" if scenario.robot.prismatic.any() else scenario.units
        try:
            csv = folder.file("trajectory.csv")
            export.write_csv(csv, result.trajectory, rate, units, names, max_rows)
            export.write_joint_trajectory(
                folder.file("joint_trajectory.json"),
                result.trajectory,
                names,
                1.0 / rate,
                max_rows,
                ros1,
            )
            if figures:
                _figures(result, folder, scenario)
            if html:
                plotting.write_animation(
                    folder.file("animation.html"),
                    result.inputs.robot,
                    result.trajectory,
                    result.inputs.obstacles,
                    title=f"{scenario.name}: T = {result.trajectory.duration:.3f} s",
                )
            export.write_result_json(folder.file("result.json"), result, names)
        except OSError as error:  # a full disk: what was staged goes, the earlier files stay
            raise OutputFailed(
                f"{folder.path}: writing the outputs failed: {error.strerror or error}"
            ) from None
        return folder.commit()


def _both_families(shape: ShapeFront, seconds: float) -> str:
    """The minimum times of both families side by side."""
    return (
        f"minimum time: paper family {seconds_text(shape.paper_min_time)}, jerk-step family "
        f"{seconds_text(shape.min_time)} (shape freedom, {len(shape.solves)} solves in "
        f"{seconds:.2f} s)"
    )


def run(scenario: Scenario, out: Path, options: RunOptions | None = None) -> int:
    """Plan ``scenario``, write the outputs into ``out`` and return the exit code."""
    options = RunOptions() if options is None else options
    scenario = _configured(scenario, options)
    check_rows(scenario, options)
    with OutputFolder(out) as folder:  # checked, and held, before the plan starts
        result = _plan(scenario, options.quiet)
        written = write_outputs(
            scenario,
            result,
            folder,
            options.rate,
            options.figures,
            options.max_rows,
            options.ros1,
            options.html,
        )
    if not result.success:
        complain(f"{scenario.name}: {result.message}")
        return 1
    if not options.quiet:
        T, S2 = result.trajectory.duration, result.trajectory.jerk_objective
        swarm, refinement = result.timings["swarm"], result.timings["refinement"]
        lines = [
            f"{scenario.name}: {result.message}",
            f"selected ({result.config.selection}"
            f"{'' if result.selection_met else ', not met'}): T = {T:.4f} s, "
            f"S2 = {S2:.4g} rad/s^3; front of {len(result.front)}; "
            f"swarm {swarm:.2f} s, refinement {refinement:.2f} s",
        ]
        if result.shape is not None:
            lines.append(_both_families(result.shape, result.timings["shape"]))
        say(*lines, *(f"wrote {path}" for path in written))
    return 0
