"""One plan on workers: a swarm's batches split over them, the refinement's solves handed out.

:func:`workers` (``plan(..., executor=...)`` or ``PlannerConfig(workers=n)``) splits each batch
the swarm evaluates into contiguous chunks, one per worker, and hands out the refinement's
member solves one per call, on any ``concurrent.futures.Executor`` (a process pool, a thread
pool) or a ``dask.distributed.Client`` (through its executor interface). Only the evaluations
and the solves move: every random draw stays with the swarm in the calling process, a
candidate's evaluation does not depend on the other candidates of its batch, and a solve does
not depend on the solves before it, so the front is the same as serial, bit for bit.

The problem travels to the workers once per process, not once per batch: a call carries the
pickled problem and its content hash, and each worker process keeps the problems (and
refiners) it has rebuilt (:class:`_ProblemHandle`).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import signal
import threading
from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Protocol, TypeGuard, TypeVar, cast

import numpy as np

from ..config import RefineConfig
from ..errors import InvalidInput
from ..optimize.pareto import Rivals
from ..optimize.problem import Evaluation, TrajectoryProblem
from ..optimize.refine import Job, Refinement, Refiner, run_job

# --------------------------------------------------------------------------- executors


class _DaskClient(Protocol):
    """What is used of a ``dask.distributed.Client`` (Dask stays an optional dependency)."""

    def get_executor(self, *, pure: bool) -> Executor: ...

    def nthreads(self) -> dict[str, int]: ...


def is_dask_client(obj: object) -> TypeGuard[_DaskClient]:
    """Whether ``obj`` is a ``dask.distributed.Client`` (checked without importing Dask)."""
    return any(
        f"{c.__module__}.{c.__qualname__}" == "distributed.client.Client" for c in type(obj).__mro__
    )


def check_executor(executor: object, name: str = "executor") -> None:
    """Raise :class:`InvalidInput` unless ``executor`` is None, a number of worker processes
    ``>= 1``, a ``concurrent.futures.Executor`` or a ``dask.distributed.Client``."""
    if executor is None or isinstance(executor, Executor) or is_dask_client(executor):
        return
    if isinstance(executor, (int, np.integer)) and not isinstance(executor, bool):
        if executor >= 1:
            return
    raise InvalidInput(
        f"{name} must be None, a number of worker processes >= 1, a "
        f"concurrent.futures.Executor or a dask.distributed.Client, got {executor!r}"
    )


def resolve_executor(executor: object) -> tuple[Executor, int, bool]:
    """``(executor, workers, owned)`` for an executor argument other than None.

    ``workers`` is how many calls can run at once (the chunks a batch is split into); ``owned``
    says the executor was started here and must be shut down by the caller.
    """
    check_executor(executor)
    if executor is None:
        raise InvalidInput("executor is None: there is no executor to resolve")
    if is_dask_client(executor):
        return executor.get_executor(pure=False), _dask_threads(executor), False
    if isinstance(executor, Executor):
        client = getattr(executor, "_client", None)  # distributed's ClientExecutor
        if client is not None and is_dask_client(client):
            return executor, _dask_threads(client), False
        count = getattr(executor, "_max_workers", None) or os.cpu_count() or 1
        return executor, int(count), False
    assert isinstance(executor, (int, np.integer))  # check_executor lets only a count through
    pool = ProcessPoolExecutor(int(executor), initializer=_ignore_interrupts)
    return pool, int(executor), True


def _ignore_interrupts() -> None:
    """Ctrl-C goes to every process of the terminal's group: the caller stops the run (and
    this pool), its workers must not each die with a traceback of their own."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def release(pool: Executor, owned: bool, interrupted: bool) -> None:
    """Shut down a pool :func:`resolve_executor` started (``owned``); after an interrupt its
    worker processes are stopped at once rather than waited for."""
    if not owned:
        return
    if interrupted and isinstance(pool, ProcessPoolExecutor):
        # No public way to stop a busy pool before Python 3.14's terminate_workers.
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


def _dask_threads(client: _DaskClient) -> int:
    return max(1, sum(client.nthreads().values()))


# --------------------------------------------------------------------------- workers

# Per process: what was rebuilt from a handle, by its problem's content hash, then by (thread,
# what: the problem itself or a refine config). Threads of a thread pool each get their own
# copies, since the collision checker's warm-start state and CasADi's functions are per object.
# The copies of the most recent problems are kept, however many threads share a worker.
_BUILT: OrderedDict[str, dict[tuple, TrajectoryProblem | Refiner]] = OrderedDict()
_PROBLEMS_KEPT = 8
_BUILT_LOCK = threading.Lock()
_Built = TypeVar("_Built", TrajectoryProblem, Refiner)


def _cached(token: str, key: tuple, build: Callable[[], _Built]) -> _Built:
    with _BUILT_LOCK:
        found = _BUILT.get(token, {}).get(key)
        if found is not None:
            _BUILT.move_to_end(token)
            # The key says what was stored: (thread, None) a problem, (thread, config) a
            # refiner, and every caller asks for the same kind under the same key.
            return cast(_Built, found)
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


def _evaluate_rows(handle: _ProblemHandle, X: np.ndarray, rivals: Rivals | None) -> Evaluation:
    return handle.problem().evaluate(X, rivals)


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

    def evaluate(self, X: object, rivals: Rivals | None = None) -> Evaluation:
        X = np.asarray(X, dtype=float)
        pieces = max(1, min(self.workers, X.shape[0] if X.ndim else 1))
        if X.ndim != 2:
            chunks = [(X, rivals)]
        else:
            rows = np.array_split(np.arange(X.shape[0]), pieces)
            chunks = [(X[r], None if rivals is None else rivals.take(r)) for r in rows]
        futures = [self.executor.submit(_evaluate_rows, self._handle, *c) for c in chunks]
        return Evaluation.concatenate([f.result() for f in futures])

    def run_jobs(
        self,
        refiner: Refiner,
        jobs: Sequence[Job],
        callback: Callable[[Refinement], None] | None = None,
    ) -> list[Refinement]:
        """:func:`hybridplan.optimize.refine.run_serially` on the workers: the records in the
        order of ``jobs``; ``callback`` here as each solve ends (in completion order)."""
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
        # as_completed has yielded every future (or raised): each slot holds its record.
        return cast(list[Refinement], done)


@contextmanager
def workers(problem: TrajectoryProblem, executor: object) -> Iterator[Workers | None]:
    """The :class:`Workers` of ``executor`` for ``problem``, or ``None`` (work in this process)
    when ``executor`` is ``None``; a pool started here (``executor`` a number of processes) is
    shut down on exit."""
    if executor is None:
        yield None
        return
    pool, count, owned = resolve_executor(executor)
    interrupted = False
    try:
        yield Workers(problem, pool, count)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        release(pool, owned, interrupted)
