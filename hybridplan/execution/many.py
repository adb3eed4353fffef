"""Many planning tasks at once: one task per worker call, the results in order.

:func:`plan_many` runs on the executors of :mod:`.workers` (a process pool, a thread pool, a
Dask client); a task that raises leaves its error in its own slot, the others are kept.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import as_completed
from dataclasses import dataclass
from os import PathLike
from typing import Any, cast

from .._validation import check_callable
from ..config import PlannerConfig
from ..errors import InvalidInput
from ..io.scenario import Scenario, load_scenario
from ..planner import plan
from ..result import PlanResult
from .workers import check_executor, release, resolve_executor


@dataclass(frozen=True)
class TaskResult:
    """One task of :func:`plan_many`: its :class:`PlanResult`, or the error it raised.

    ``ok`` is true when the task ran to the end (its ``result.success`` may still be false: no
    feasible trajectory is an answer, not an error). ``traceback`` is the formatted traceback
    from the worker (empty when ``ok``); ``seconds`` the task's wall time where it ran.
    """

    name: str
    result: PlanResult | None
    error: BaseException | None = None
    traceback: str = ""
    seconds: float = float("nan")

    @property
    def ok(self) -> bool:
        return self.error is None

    def unwrap(self) -> PlanResult:
        """The result, or the task's error raised here."""
        if self.error is not None:
            raise self.error
        assert self.result is not None  # a task that raised no error has its result
        return self.result


# A Scenario, a scenario file path, or a mapping of plan() keyword arguments.
Task = Scenario | str | PathLike[str] | Mapping[str, Any]


def _task_name(index: int, task: Task) -> str:
    if isinstance(task, Scenario):
        return task.name
    if isinstance(task, (str, PathLike)):
        return os.fspath(task)
    if isinstance(task, Mapping):
        return str(task.get("name", f"task {index}"))
    raise InvalidInput(
        f"tasks[{index}] must be a Scenario, a scenario file path or a mapping of plan() "
        f"keyword arguments, got {type(task).__name__}"
    )


def _portable(error: BaseException) -> BaseException:
    """``error`` if it survives pickling (to come back from a worker), else a RuntimeError
    with its type and message."""
    try:
        pickle.loads(pickle.dumps(error))
    except Exception:
        return RuntimeError(f"{type(error).__name__}: {error}")
    return error


def run_task(name: str, task: Task, on_worker: bool = False) -> TaskResult:
    """Plan one task where this runs (a worker); errors are caught into the result.

    ``on_worker`` plans the task in this process whatever its ``config.workers`` says: on a
    worker, the workers already are the parallelism (and Dask's daemonic worker processes
    cannot start a pool of their own).
    """
    start = time.perf_counter()
    try:
        if isinstance(task, (str, PathLike)):
            task = load_scenario(task)
        if isinstance(task, Scenario):
            kwargs = task.plan_arguments()
        else:
            kwargs = {k: v for k, v in task.items() if k != "name"}
        config = kwargs.get("config")
        if on_worker and isinstance(config, PlannerConfig) and config.workers is not None:
            kwargs["config"] = dataclasses.replace(config, workers=None)
        result = plan(**kwargs)
    except Exception as error:
        text = traceback.format_exc()
        return TaskResult(name, None, _portable(error), text, time.perf_counter() - start)
    return TaskResult(name, result, seconds=time.perf_counter() - start)


def plan_many(
    tasks: Sequence[Task],
    *,
    executor: object = None,
    callback: Callable[[int, TaskResult], None] | None = None,
) -> list[TaskResult]:
    """Plan every task and return one :class:`TaskResult` per task, in the order given.

    Parameters
    ----------
    tasks : sequence
        Each a :class:`hybridplan.Scenario`, the path of a scenario file (read where the task
        runs), or a mapping of :func:`hybridplan.plan` keyword arguments (``via``,
        ``obstacles``, ``limits``, ``robot``, ``config``, ...; an optional ``"name"`` key names
        the task and is not passed on).
    executor : None, int, concurrent.futures.Executor or dask.distributed.Client
        ``None`` plans serially in this process; an integer starts a process pool of that size
        for the call; an executor or a Dask client (owned, and shut down, by the caller) runs one
        task per call. With Dask, a task whose worker dies is retried on another worker. On an
        executor each task is planned serially in its worker (a task's ``config.workers`` is
        set aside; the results do not depend on it).
    callback : callable, optional
        ``callback(index, task_result)`` in this process as each task ends (in completion
        order): progress on long runs.

    Returns
    -------
    list of TaskResult
        A task that raised (an invalid scenario, bad arguments, a worker lost for good) has
        ``ok`` false and its error in ``error``; every other task's result is kept.
    """
    if isinstance(tasks, (str, PathLike, Mapping)) or not isinstance(tasks, Sequence):
        raise InvalidInput(f"tasks must be a sequence of tasks, got {type(tasks).__name__}")
    names = [_task_name(i, task) for i, task in enumerate(tasks)]
    check_callable("callback", callback)
    results: list[TaskResult | None] = [None] * len(tasks)
    if executor is None:
        for i, task in enumerate(tasks):
            results[i] = found = run_task(names[i], task)
            if callback is not None:
                callback(i, found)
        return cast(list[TaskResult], results)  # every slot was filled above
    check_executor(executor)
    pool, _, owned = resolve_executor(executor)
    interrupted = False
    try:
        futures = {pool.submit(run_task, names[i], task, True): i for i, task in enumerate(tasks)}
        for future in as_completed(futures):
            i = futures[future]
            try:
                found = future.result()
            except Exception as error:  # the call itself failed: a lost worker, pickling
                found = TaskResult(names[i], None, error, traceback.format_exc())
            results[i] = found
            if callback is not None:
                callback(i, found)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        release(pool, owned, interrupted)
    # as_completed has yielded every future (or raised): each slot holds its task's result.
    return cast(list[TaskResult], results)
