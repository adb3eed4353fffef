"""``hybridplan plan-many``: many scenario files planned at once, a summary of all of them.

Every file is read first: an unreadable or invalid one is reported and the others are still
planned. The scenes run on a local process pool or a Dask cluster
(:func:`hybridplan.plan_many`); this process writes each scene's outputs as it ends, into a
folder of its own under the output folder, and the summary last.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import enum
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import cast

from tqdm import tqdm

from ..errors import HybridplanError, InvalidInput, NotSupportedYet, OutputFailed
from ..execution.many import TaskResult, plan_many
from ..io.outputs import OutputFolder
from ..io.scenario import Scenario, load_scenario
from ..optimize.front import PlanStatus
from ..result import PlanResult
from .arguments import RunOptions
from .single import _configured, check_rows, write_outputs
from .terminal import clean, complain, one_line, say

# What reading a scenario file can raise for a bad file (not a bug): the scene is invalid.
INVALID = (InvalidInput, NotSupportedYet, OSError)
SUMMARY = "summary.csv"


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


def _safe_stem(stem: str) -> str:
    """A file's stem as a folder name that cannot land on the output folder itself, its
    summary or a staging folder (``..toml`` has the stem ``.``, ``summary.csv.toml`` the stem
    of the summary)."""
    if stem in ("", ".", "..") or stem.startswith(".hybridplan-"):
        return f"scene{stem}".replace(".", "_")
    return stem


def folder_names(paths: Sequence[Path]) -> list[str]:
    """One output folder name per file: its stem, then ``<stem>_2``, ``<stem>_3``, ... for later
    files of the same stem (never another file's own stem, nor the summary's name)."""
    stems = [_safe_stem(Path(p).stem) for p in paths]
    reserved, used, names = set(stems), {SUMMARY}, []
    for stem in stems:
        name, k = stem, 2
        while name in used or (name != stem and name in reserved):
            name, k = f"{stem}_{k}", k + 1
        used.add(name)
        names.append(name)
    return names


def _read(paths: Sequence[Path], options: RunOptions) -> list[_Scene]:
    scenes = [_Scene(Path(p), name) for p, name in zip(paths, folder_names(paths))]
    for scene in scenes:
        try:
            scenario = _configured(load_scenario(scene.path), options)
            check_rows(scenario, options)
        except INVALID as error:
            # A scenario error names the file first, as the table's first column already does.
            scene.reason = one_line(error).removeprefix(f"{scene.path}: ")
        else:
            scene.scenario = scenario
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


def _connect(
    client_class: type, address: str, timeout: float, stack: contextlib.ExitStack
) -> object:
    try:
        client = client_class(address, timeout=timeout)
    except (OSError, ValueError) as error:
        raise InvalidInput(
            f"--scheduler {address}: expected the address of a running Dask scheduler, "
            f"no answer within {timeout:g} s (--connect-timeout): {one_line(error)}"
        ) from None
    stack.callback(client.close)
    return client


def _finish(scene: _Scene, task: TaskResult, out: Path, options: RunOptions) -> None:
    """Record a finished task and write its outputs (here: workers may not share our disk)."""
    scene.seconds = task.seconds
    if not task.ok:
        error = task.error
        text = one_line(error) if isinstance(error, HybridplanError) else None
        scene.status = SceneStatus.ERROR
        scene.reason = text or one_line(f"{type(error).__name__}: {error}")
        return
    assert scene.scenario is not None  # only scenes that were read are planned
    assert task.result is not None  # a task that raised no error has its result
    scene.result = task.result
    scene.status = SceneStatus(task.result.status.value)
    if not task.result.success:
        scene.reason = one_line(task.result.message)
    try:
        write_outputs(
            scene.scenario,
            task.result,
            out / scene.folder,
            options.rate,
            options.figures,
            options.max_rows,
            options.ros1,
            options.html,
        )
    except (OSError, HybridplanError) as error:
        scene.status = SceneStatus.ERROR
        scene.reason = f"writing the outputs failed: {one_line(error)}"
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


def _table(scenes: Sequence[_Scene], out: Path) -> list[str]:
    formats = {2: "{:.4f}", 3: "{:.4g}", 5: "{:.4g}", 6: "{:.2f}"}
    rows = []
    for scene in scenes:
        values = list(_row(scene))
        if values[7] is not None:
            values[7] = str(out / values[7])
        rows.append(
            [
                "-" if v is None else clean(formats.get(i, "{}").format(v))
                for i, v in enumerate(values)
            ]
        )
    widths = [max(len(c), *(len(row[i]) for row in rows)) for i, c in enumerate(COLUMNS)]
    numeric = {2, 3, 4, 5, 6}

    def line(cells: Sequence[str]) -> str:
        padded = (
            c.rjust(w) if i in numeric else c.ljust(w)
            for i, (c, w) in enumerate(zip(cells, widths))
        )
        return "  ".join(padded).rstrip()

    return [line(COLUMNS), line(["-" * w for w in widths]), *map(line, rows)]


def _csv_cell(value: object) -> object:
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else value


def _write_summary(scenes: Sequence[_Scene], path: Path) -> None:
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*COLUMNS, "reason"])
        for scene in scenes:
            # Full precision, and empty cells where the table prints "-".
            values = [_csv_cell(v) for v in _row(scene)]
            writer.writerow([*values, scene.reason])


def run_many(
    paths: Sequence[Path],
    out: Path,
    options: RunOptions | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    connect_timeout: float = 5.0,
) -> int:
    """Plan every scenario file of ``paths``, write each one's outputs into ``out/<stem>`` and
    the summary into ``out/summary.csv``; return the exit code.

    The scenes run on the Dask cluster of ``scheduler`` if given (waiting at most
    ``connect_timeout`` seconds for it to answer), else on a local pool of ``workers``
    processes (default: one per CPU, at most one per scene); with one worker they are planned
    in this process. Distributed over workers, a scenario's own ``planner.workers`` is set
    aside by :func:`hybridplan.plan_many` (the scenes already share the workers); in this
    process it is kept.
    """
    start = time.perf_counter()
    options = RunOptions() if options is None else options
    client_class = _dask_client_class() if scheduler is not None else None
    scenes = _read(paths, options)
    valid = [scene for scene in scenes if scene.scenario is not None]
    with contextlib.ExitStack() as stack:
        executor: object = None
        if valid and client_class is not None:
            assert scheduler is not None  # client_class is looked up only for a scheduler
            executor = _connect(client_class, scheduler, connect_timeout, stack)
        elif valid:
            processes = min(workers or os.cpu_count() or 1, len(valid))
            executor = processes if processes > 1 else None
        summary = stack.enter_context(OutputFolder(out, (SUMMARY,)))  # checked before planning
        bar = tqdm(
            total=len(valid), desc="scenes", unit="scene", disable=True if options.quiet else None
        )

        def finished(index: int, task: TaskResult) -> None:
            _finish(valid[index], task, out, options)
            bar.set_postfix_str(clean(f"{valid[index].path.name}: {valid[index].status.value}"))
            bar.update(1)

        try:
            tasks = cast(list[Scenario], [scene.scenario for scene in valid])  # all were read
            plan_many(tasks, executor=executor, callback=finished)
        finally:
            bar.close()
        try:
            _write_summary(scenes, summary.file(SUMMARY))
        except OSError as error:  # a full disk: the earlier summary stays
            raise OutputFailed(
                f"{summary.path}: writing {SUMMARY} failed: {error.strerror or error}"
            ) from None
        (written,) = summary.commit()
    if not options.quiet:
        counts = ", ".join(
            f"{sum(s.status is status for s in scenes)} {status.value}"
            for status in SceneStatus
            if status is not SceneStatus.PENDING
        )
        wall = time.perf_counter() - start
        say(
            *_table(scenes, out), f"{len(scenes)} scenes in {wall:.1f} s: {counts}; wrote {written}"
        )
    for scene in scenes:
        if scene.status is not SceneStatus.OK:
            complain(f"{scene.path}: {scene.status.value}: {scene.reason}")
    if any(scene.status is SceneStatus.INVALID for scene in scenes):
        return 2
    return 1 if any(scene.status is not SceneStatus.OK for scene in scenes) else 0
