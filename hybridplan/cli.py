"""The ``hybridplan`` command: plan a scenario file, many at once, or the paper benchmark.

    hybridplan plan SCENE.toml --out DIR [--seed N] [--no-refine] [--rate HZ] [--quiet]
                    [--no-figures]
    hybridplan plan-many SCENE.toml... --out DIR [--scheduler ADDRESS | --workers N]
                         [--seed N] [--no-refine] [--rate HZ] [--quiet] [--no-figures]
    hybridplan demo --out DIR [--seed N] [--no-refine] [--rate HZ] [--quiet] [--no-figures]

``plan`` and ``demo`` write ``result.json`` (the front, the selection, metrics, timings, solver
statuses, versions), ``trajectory.csv`` (t and q, qd, qdd, qddd per joint at the rate, in the
scenario's angle units; radians for an arm with a prismatic joint)
and PNG plots (the front, the joints with their limits, the clearance with obstacles). Exit
code 0 on success, 1 when no feasible trajectory exists, 2 for an invalid scenario or option,
each failure with a one-line reason on stderr.

``plan-many`` reads every file first (an invalid one is reported and the others go on), plans
the valid ones with :func:`hybridplan.plan_many` on a local process pool (``--workers``, by
default one process per CPU; one worker plans in this process) or on a Dask cluster
(``--scheduler``), and writes the same files as ``plan`` into ``DIR/<file stem>/`` (a numeric
suffix tells apart files of the same stem), in this process as each scene ends. It prints a
table of the scenes (``DIR/summary.csv`` holds the same), each failure's reason on stderr, and
exits 0 when every scene planned, 1 when one had no feasible trajectory or raised while
planning, 2 when a file was invalid (2 wins over 1).
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import enum
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, cast

from tqdm import tqdm

from . import paper, plotting
from .config import PlannerConfig
from .errors import HybridplanError, InvalidInput, NotSupportedYet
from .execution.many import TaskResult, plan_many
from .io import export
from .io.scenario import Scenario, load_scenario
from .optimize.front import PlanStatus
from .optimize.refine import Refinement
from .planner import plan
from .result import PlanResult
from .robot import puma560

if TYPE_CHECKING:  # only for annotations: the figures import matplotlib when they are made
    from matplotlib.figure import Figure

# What reading a scenario file can raise for a bad file (not a bug): exit code 2.
_INVALID = (InvalidInput, NotSupportedYet, OSError)


def _rate(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive, finite rate in Hz, got {text!r}")
    return value


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(
            f"expected a whole number of worker processes >= 1, got {text!r}"
        )
    return value


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hybridplan", description="Time-jerk optimal trajectories through via-points."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("plan", help="plan the scenario of a TOML file")
    run.add_argument("scene", type=Path, help="scenario file (TOML; see docs/scenarios.md)")
    many = commands.add_parser(
        "plan-many",
        help="plan several scenario files at once, on local processes or a Dask cluster",
        description="Plan every scenario file, one task per file, and write the files of "
        "`plan` for each into OUT/<file stem>/ (OUT/<stem>_2/, ... for a repeated stem); print "
        "a table of the scenes and write it as OUT/summary.csv. An invalid file is reported "
        "and the others still planned. Exit code 0 when every scene planned, 1 when one had "
        "no feasible trajectory or raised while planning, 2 when a file was invalid.",
    )
    many.add_argument("scenes", nargs="+", type=Path, metavar="SCENE", help="scenario files (TOML)")
    where = many.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="plan on the Dask cluster of this scheduler (tcp://host:8786); needs the "
        '"hybridplan[dask]" extra',
    )
    where.add_argument(
        "--workers",
        type=_workers,
        default=None,
        metavar="N",
        help="local worker processes (default: one per CPU; 1 plans in this process)",
    )
    demo = commands.add_parser("demo", help="plan the paper benchmark on its defaults")
    for sub in (run, many, demo):
        sub.add_argument("--out", required=True, type=Path, help="directory for the outputs")
        sub.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
        sub.add_argument(
            "--no-refine", action="store_true", help="the swarm alone (no Ipopt refinement)"
        )
        sub.add_argument(
            "--rate", type=_rate, default=1000.0, help="trajectory.csv sample rate (Hz, 1000)"
        )
        sub.add_argument("--quiet", action="store_true", help="no progress and no summary")
        sub.add_argument(
            "--no-figures",
            action="store_true",
            help="write result.json and trajectory.csv only, no PNG plots (faster for batches)",
        )
    return parser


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

    def close(self) -> None:
        self._swarm.close()
        if self._refine is not None:
            self._refine.close()


def _figures(result: PlanResult, out: Path, deg: bool) -> list[Path]:
    items: list[tuple[str, Callable[[], Figure]]] = [
        (
            "front.png",
            (lambda: plotting.plot_refinement(result))
            if result.swarm_front is not None
            else (lambda: plotting.plot_front(result.front, result.selected, deg=deg)),
        ),
        (
            "joints.png",
            lambda: plotting.plot_joint_kinematics(
                result.trajectory, result.inputs.limits, deg=deg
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
    written = []
    for name, make in items:
        plotting.save_figure(make(), out / name)
        written.append(out / name)
    return written


def _configured(scenario: Scenario, seed: int | None, refine: bool) -> Scenario:
    """``scenario`` with ``--seed`` and ``--no-refine`` applied to its configuration."""
    config = scenario.config
    if seed is not None:
        config = dataclasses.replace(config, seed=seed)
    if not refine:
        config = dataclasses.replace(config, refine="none")
    return dataclasses.replace(scenario, config=config)


def _plan(scenario: Scenario, quiet: bool) -> PlanResult:
    """Plan ``scenario`` here, with progress bars."""
    progress = _Progress(scenario.config, quiet)
    try:
        return plan(
            **scenario.plan_arguments(),
            callback=progress.swarm,
            refine_callback=progress.refined,
        )
    finally:
        progress.close()


def write_outputs(
    scenario: Scenario, result: PlanResult, out: Path, rate: float, figures: bool = True
) -> list[Path]:
    """Write ``result.json``, ``trajectory.csv`` (at ``rate`` Hz) and, with ``figures``, the PNG
    plots of a plan of ``scenario`` into ``out`` (created if missing); return the paths
    written."""
    out.mkdir(parents=True, exist_ok=True)
    names = scenario.joint_names
    # A prismatic joint's positions are metres in any file: degrees only for all-revolute arms.
    units = "rad" if scenario.robot.prismatic.any() else scenario.units
    return [
        export.write_result_json(out / "result.json", result, names),
        export.write_csv(out / "trajectory.csv", result.trajectory, rate, units, names),
        *(_figures(result, out, units == "deg") if figures else ()),
    ]


def run(
    scenario: Scenario,
    out: Path,
    seed: int | None = None,
    refine: bool = True,
    rate: float = 1000.0,
    quiet: bool = False,
    figures: bool = True,
) -> int:
    """Plan ``scenario``, write the outputs into ``out`` and return the exit code."""
    scenario = _configured(scenario, seed, refine)
    result = _plan(scenario, quiet)
    written = write_outputs(scenario, result, out, rate, figures)
    if not result.success:
        print(f"hybridplan: {scenario.name}: {result.message}", file=sys.stderr)
        return 1
    if not quiet:
        T, S2 = result.front.objectives[result.selected]
        swarm, refinement = result.timings["swarm"], result.timings["refinement"]
        lines = [
            f"{scenario.name}: {result.message}",
            f"selected: T = {T:.4f} s, S2 = {S2:.4g} rad/s^3; front of {len(result.front)}; "
            f"swarm {swarm:.2f} s, refinement {refinement:.2f} s",
            *(f"wrote {path}" for path in written),
        ]
        print("\n".join(lines))
    return 0


# --------------------------------------------------------------------------- plan-many


class SceneStatus(enum.Enum):
    """How one file of ``plan-many`` ended (the summary's ``status`` column)."""

    PENDING = "pending"  # read, not planned yet
    OK = PlanStatus.OK.value
    INFEASIBLE = PlanStatus.INFEASIBLE.value
    COLLIDING = PlanStatus.COLLIDING.value
    ERROR = "error"  # planning raised, or writing the outputs failed
    INVALID = "invalid"  # the file could not be read as a scenario


@dataclasses.dataclass
class _Scene:
    """One file of ``plan-many``: what was read, planned and written."""

    path: Path
    folder: str  # the name of its output folder under DIR
    scenario: Scenario | None = None
    status: SceneStatus = SceneStatus.INVALID
    reason: str = ""  # one line, for every status but ok
    result: PlanResult | None = None
    seconds: float = math.nan
    written: bool = False


# The summary's columns; summary.csv adds "reason".
COLUMNS = (
    "scene",
    "status",
    "T [s]",
    "S2 [rad/s^3]",
    "front",
    "clearance [m]",
    "seconds",
    "folder",
)


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def folder_names(paths: Sequence[Path]) -> list[str]:
    """One output folder name per file: its stem, then ``<stem>_2``, ``<stem>_3``, ... for later
    files of the same stem (never another file's own stem)."""
    stems = [Path(p).stem for p in paths]
    reserved, used, names = set(stems), set(), []
    for stem in stems:
        name, k = stem, 2
        while name in used or (name != stem and name in reserved):
            name, k = f"{stem}_{k}", k + 1
        used.add(name)
        names.append(name)
    return names


def _read(paths: Sequence[Path], seed: int | None, refine: bool) -> list[_Scene]:
    scenes = [_Scene(Path(p), name) for p, name in zip(paths, folder_names(paths))]
    for scene in scenes:
        try:
            scene.scenario = _configured(load_scenario(scene.path), seed, refine)
        except _INVALID as error:
            # A scenario error names the file first, as the table's first column already does.
            scene.reason = _one_line(error).removeprefix(f"{scene.path}: ")
        else:
            scene.status = SceneStatus.PENDING
    return scenes


def _dask_client_class() -> type:
    try:
        from distributed import Client
    except ImportError:
        raise InvalidInput(
            "--scheduler needs Dask's distributed package, which is not installed: "
            'pip install "hybridplan[dask]"'
        ) from None
    return Client


def _connect(client_class: type, address: str, stack: contextlib.ExitStack) -> object:
    try:
        client = client_class(address)
    except (OSError, ValueError) as error:
        raise InvalidInput(
            f"--scheduler {address}: expected the address of a running Dask scheduler, "
            f"could not connect: {_one_line(error)}"
        ) from None
    stack.callback(client.close)
    return client


def _finish(scene: _Scene, task: TaskResult, out: Path, rate: float, figures: bool) -> None:
    """Record a finished task and write its outputs (here: workers may not share our disk)."""
    scene.seconds = task.seconds
    if not task.ok:
        error = task.error
        text = _one_line(error) if isinstance(error, HybridplanError) else None
        scene.status = SceneStatus.ERROR
        scene.reason = text or _one_line(f"{type(error).__name__}: {error}")
        return
    assert scene.scenario is not None  # only scenes that were read are planned
    assert task.result is not None  # a task that raised no error has its result
    scene.result = task.result
    scene.status = SceneStatus(task.result.status.value)
    if not task.result.success:
        scene.reason = _one_line(task.result.message)
    try:
        write_outputs(scene.scenario, task.result, out / scene.folder, rate, figures)
    except (OSError, HybridplanError) as error:
        scene.status = SceneStatus.ERROR
        scene.reason = f"writing the outputs failed: {_one_line(error)}"
    else:
        scene.written = True


def _row(scene: _Scene) -> tuple:
    """The scene's summary values (None where there is none), in :data:`COLUMNS`' order."""
    r = scene.result
    T = S2 = size = clearance = None
    if r is not None:
        T, S2 = (float(v) for v in r.front.objectives[r.selected])
        size = len(r.front)
        assert scene.scenario is not None  # a scene with a result was read
        if scene.scenario.obstacles and math.isfinite(r.clearance):
            clearance = float(r.clearance)
    seconds = scene.seconds if math.isfinite(scene.seconds) else None
    folder = scene.folder if scene.written else None
    return (str(scene.path), scene.status.value, T, S2, size, clearance, seconds, folder)


def _table(scenes: Sequence[_Scene], out: Path) -> str:
    formats = {2: "{:.4f}", 3: "{:.4g}", 5: "{:.4g}", 6: "{:.2f}"}
    rows = []
    for scene in scenes:
        values = list(_row(scene))
        if values[7] is not None:
            values[7] = str(out / values[7])
        rows.append(
            ["-" if v is None else formats.get(i, "{}").format(v) for i, v in enumerate(values)]
        )
    widths = [max(len(c), *(len(row[i]) for row in rows)) for i, c in enumerate(COLUMNS)]
    numeric = {2, 3, 4, 5, 6}

    def line(cells: Sequence[str]) -> str:
        padded = (
            c.rjust(w) if i in numeric else c.ljust(w)
            for i, (c, w) in enumerate(zip(cells, widths))
        )
        return "  ".join(padded).rstrip()

    return "\n".join([line(COLUMNS), line(["-" * w for w in widths]), *map(line, rows)])


def _csv_cell(value: object) -> object:
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else value


def _write_summary(scenes: Sequence[_Scene], path: Path) -> Path:
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*COLUMNS, "reason"])
        for scene in scenes:
            # Full precision, and empty cells where the table prints "-".
            values = [_csv_cell(v) for v in _row(scene)]
            writer.writerow([*values, scene.reason])
    return path


def run_many(
    paths: Sequence[Path],
    out: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    seed: int | None = None,
    refine: bool = True,
    rate: float = 1000.0,
    quiet: bool = False,
    figures: bool = True,
) -> int:
    """Plan every scenario file of ``paths``, write each one's outputs into ``out/<stem>`` and
    the summary into ``out/summary.csv``; return the exit code.

    The scenes run on the Dask cluster of ``scheduler`` if given, else on a local pool of
    ``workers`` processes (default: one per CPU, at most one per scene); with one worker they
    are planned in this process. Distributed over workers, a scenario's own
    ``planner.workers`` is set aside by :func:`hybridplan.plan_many` (the scenes already share
    the workers); in this process it is kept.
    """
    start = time.perf_counter()
    client_class = _dask_client_class() if scheduler is not None else None
    scenes = _read(paths, seed, refine)
    valid = [scene for scene in scenes if scene.scenario is not None]
    with contextlib.ExitStack() as stack:
        executor: object = None
        if valid and client_class is not None:
            assert scheduler is not None  # client_class is looked up only for a scheduler
            executor = _connect(client_class, scheduler, stack)
        elif valid:
            processes = min(workers or os.cpu_count() or 1, len(valid))
            executor = processes if processes > 1 else None
        out.mkdir(parents=True, exist_ok=True)
        bar = tqdm(total=len(valid), desc="scenes", unit="scene", disable=True if quiet else None)

        def finished(index: int, task: TaskResult) -> None:
            _finish(valid[index], task, out, rate, figures)
            bar.set_postfix_str(f"{valid[index].path.name}: {valid[index].status.value}")
            bar.update(1)

        try:
            tasks = cast(list[Scenario], [scene.scenario for scene in valid])  # all were read
            plan_many(tasks, executor=executor, callback=finished)
        finally:
            bar.close()
    summary = _write_summary(scenes, out / "summary.csv")
    if not quiet:
        counts = ", ".join(
            f"{sum(s.status is status for s in scenes)} {status.value}"
            for status in SceneStatus
            if status is not SceneStatus.PENDING
        )
        wall = time.perf_counter() - start
        print(_table(scenes, out))
        print(f"{len(scenes)} scenes in {wall:.1f} s: {counts}; wrote {summary}", flush=True)
    for scene in scenes:
        if scene.status is not SceneStatus.OK:
            print(
                f"hybridplan: {scene.path}: {scene.status.value}: {scene.reason}", file=sys.stderr
            )
    if any(scene.status is SceneStatus.INVALID for scene in scenes):
        return 2
    return 1 if any(scene.status is not SceneStatus.OK for scene in scenes) else 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "plan-many":
            return run_many(
                args.scenes,
                args.out,
                scheduler=args.scheduler,
                workers=args.workers,
                seed=args.seed,
                refine=not args.no_refine,
                rate=args.rate,
                quiet=args.quiet,
                figures=not args.no_figures,
            )
        scenario = demo_scenario() if args.command == "demo" else load_scenario(args.scene)
        return run(
            scenario,
            args.out,
            args.seed,
            not args.no_refine,
            args.rate,
            args.quiet,
            not args.no_figures,
        )
    except _INVALID as error:
        print(f"hybridplan: {error}", file=sys.stderr)
        return 2
    except HybridplanError as error:
        print(f"hybridplan: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
