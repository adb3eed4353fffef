"""Parallel execution: a swarm's batches split over workers, and many planning tasks at once.

Both run on any ``concurrent.futures.Executor`` (a process pool, a thread pool) or a
``dask.distributed.Client`` (through its executor interface), so the same code serves one
machine and a cluster:

- :func:`workers` (``PlannerConfig(parallel=...)``) splits each batch the swarm evaluates into
  contiguous chunks, one per worker, and hands out the refinement's member solves one per call.
  Only the evaluations and the solves move: every random draw stays with the swarm in the
  calling process, a candidate's evaluation does not depend on the other candidates of its
  batch, and a solve does not depend on the solves before it, so the front is the same as
  serial, bit for bit.
- :func:`plan_many` plans a list of tasks, one task per worker call, and returns their results
  in order; a task that raises leaves its error in its own slot.

The problem travels to the workers once per process, not once per batch: a call carries the
pickled problem and its content hash, and each worker process keeps the problems (and
refiners) it has rebuilt (:class:`_ProblemHandle`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import pickle
import threading
import time
import traceback
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from os import PathLike

import numpy as np

from .config import PlannerConfig, RefineConfig, check_parallel, is_dask_client
from .errors import InvalidInput
from .problem import TrajectoryProblem
from .refine import Job, Refinement, Refiner, run_job
from .result import Evaluation, PlanResult

# --------------------------------------------------------------------------- executors


def resolve_executor(parallel: object) -> tuple[Executor, int, bool]:
    """``(executor, workers, owned)`` for a ``PlannerConfig.parallel`` value other than None.

    ``workers`` is how many calls can run at once (the chunks a batch is split into); ``owned``
    says the executor was started here and must be shut down by the caller.
    """
    check_parallel(parallel)
    if parallel is None:
        raise InvalidInput("parallel is None: there is no executor to resolve")
    if is_dask_client(parallel):
        return parallel.get_executor(pure=False), _dask_threads(parallel), False
    if isinstance(parallel, Executor):
        client = getattr(parallel, "_client", None)  # distributed's ClientExecutor
        if client is not None and is_dask_client(client):
            return parallel, _dask_threads(client), False
        workers = getattr(parallel, "_max_workers", None) or os.cpu_count() or 1
        return parallel, int(workers), False
    return ProcessPoolExecutor(int(parallel)), int(parallel), True


def _dask_threads(client: object) -> int:
    return max(1, sum(client.nthreads().values()))


# --------------------------------------------------------------------------- workers

# Per process: what was rebuilt from a handle, by its problem's content hash, then by (thread,
# what: the problem itself or a refine config). Threads of a thread pool each get their own
# copies, since the collision checker's warm-start state and CasADi's functions are per object.
# The copies of the most recent problems are kept, however many threads share a worker.
_BUILT: OrderedDict[str, dict[tuple, TrajectoryProblem | Refiner]] = OrderedDict()
_PROBLEMS_KEPT = 8
_BUILT_LOCK = threading.Lock()


def _cached(token: str, key: tuple, build: Callable[[], object]) -> object:
    with _BUILT_LOCK:
        found = _BUILT.get(token, {}).get(key)
        if found is not None:
            _BUILT.move_to_end(token)
            return found
    value = build()
    with _BUILT_LOCK:
        _BUILT.setdefault(token, {})[key] = value
        _BUILT.move_to_end(token)
        while len(_BUILT) > _PROBLEMS_KEPT:
            _BUILT.popitem(last=False)
    return value


class _ProblemHandle:
    """A :class:`TrajectoryProblem` pickled once in the caller; rebuilt once per worker."""

    def __init__(self, problem: TrajectoryProblem) -> None:
        self.payload = pickle.dumps(problem, protocol=pickle.HIGHEST_PROTOCOL)
        self.token = hashlib.sha256(self.payload).hexdigest()

    def problem(self) -> TrajectoryProblem:
        key = (threading.get_ident(), None)
        return _cached(self.token, key, lambda: pickle.loads(self.payload))

    def refiner(self, config: RefineConfig) -> Refiner:
        """A :class:`Refiner` on this worker's copy of the problem (its symbolic spline and
        solvers are reused by the later solves of the same run)."""
        key = (threading.get_ident(), config)
        return _cached(self.token, key, lambda: Refiner(self.problem(), config))


def _evaluate_rows(handle: _ProblemHandle, X: np.ndarray) -> Evaluation:
    return handle.problem().evaluate(X)


def _run_job(handle: _ProblemHandle, config: RefineConfig, job: Job) -> Refinement:
    return run_job(handle.refiner(config), job)


class Workers:
    """An executor working on one problem: ``evaluate`` is ``problem.evaluate`` with each batch
    split over ``workers`` calls; ``run_jobs`` solves refinement jobs one per call."""

    def __init__(self, problem: TrajectoryProblem, executor: Executor, workers: int) -> None:
        self.problem = problem
        self.executor = executor
        self.workers = int(workers)
        self._handle = _ProblemHandle(problem)

    def evaluate(self, X: object) -> Evaluation:
        X = np.asarray(X, dtype=float)
        pieces = max(1, min(self.workers, X.shape[0] if X.ndim else 1))
        chunks = np.array_split(X, pieces) if X.ndim == 2 else [X]
        futures = [self.executor.submit(_evaluate_rows, self._handle, c) for c in chunks]
        return Evaluation.concatenate([f.result() for f in futures])

    def run_jobs(
        self,
        refiner: Refiner,
        jobs: Sequence[Job],
        callback: Callable[[Refinement], None] | None = None,
    ) -> list[Refinement]:
        """:func:`hybridplan.refine.run_serially` on the workers: the records in the order of
        ``jobs``; ``callback`` here as each solve ends (in completion order)."""
        if refiner.problem is not self.problem:
            raise InvalidInput("the refiner works on another problem than these workers")
        config = refiner.config
        futures = {
            self.executor.submit(_run_job, self._handle, config, job): k
            for k, job in enumerate(jobs)
        }
        done: list[Refinement | None] = [None] * len(jobs)
        try:
            for future in as_completed(futures):
                record = done[futures[future]] = future.result()
                if callback is not None:
                    callback(record)
        finally:
            for future in futures:
                future.cancel()
        return done


@contextmanager
def workers(problem: TrajectoryProblem, parallel: object) -> Iterator[Workers | None]:
    """The :class:`Workers` of ``PlannerConfig.parallel`` for ``problem``, or ``None`` (work
    in this process) when ``parallel`` is ``None``; a pool started here is shut down on exit."""
    if parallel is None:
        yield None
        return
    executor, count, owned = resolve_executor(parallel)
    try:
        yield Workers(problem, executor, count)
    finally:
        if owned:
            executor.shutdown(wait=True, cancel_futures=True)


# --------------------------------------------------------------------------- many tasks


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
        return self.result


Task = object  # a Scenario, a scenario file path, or a mapping of plan() keyword arguments


def _task_name(index: int, task: Task) -> str:
    from .scenario import Scenario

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


def run_task(name: str, task: Task, serial_swarm: bool = False) -> TaskResult:
    """Plan one task where this runs (a worker); errors are caught into the result.

    ``serial_swarm`` evaluates the task's swarm in this process whatever its
    ``config.parallel`` says: on a worker, the workers already are the parallelism (and Dask's
    daemonic worker processes cannot start a pool of their own).
    """
    from .planner import plan
    from .scenario import Scenario, load_scenario

    start = time.perf_counter()
    try:
        if isinstance(task, (str, PathLike)):
            task = load_scenario(task)
        if isinstance(task, Scenario):
            kwargs = task.plan_arguments()
        else:
            kwargs = {k: v for k, v in task.items() if k != "name"}
        config = kwargs.get("config")
        if serial_swarm and isinstance(config, PlannerConfig) and config.parallel is not None:
            kwargs["config"] = dataclasses.replace(config, parallel=None)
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
        executor each task's swarm runs serially in its worker (a task's ``config.parallel``
        is set aside; the results do not depend on it).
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
    results: list[TaskResult | None] = [None] * len(tasks)
    if executor is None:
        for i, task in enumerate(tasks):
            results[i] = run_task(names[i], task)
            if callback is not None:
                callback(i, results[i])
        return results
    pool, _, owned = resolve_executor(executor)
    try:
        futures = {pool.submit(run_task, names[i], task, True): i for i, task in enumerate(tasks)}
        for future in as_completed(futures):
            i = futures[future]
            try:
                results[i] = future.result()
            except Exception as error:  # the call itself failed: a lost worker, pickling
                results[i] = TaskResult(names[i], None, error, traceback.format_exc())
            if callback is not None:
                callback(i, results[i])
    finally:
        if owned:
            pool.shutdown(wait=True, cancel_futures=True)
    return results
