"""Parallel evaluation (PlannerConfig.workers, plan's executor) and plan_many.

The reference for every parallel run is the same computation done serially in this process:
a swarm run over a pool must give the serial front bit for bit (the random draws stay in the
driver and an evaluation does not depend on the rest of its batch), and plan_many must give, in
each slot, what a direct hp.plan call gives or the error it raises.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import re
import signal
import threading
import warnings
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import fields, is_dataclass, replace
from pathlib import Path

import numpy as np
import pytest
from conftest import SCENARIOS

import hybridplan as hp
from hybridplan import paper
from hybridplan.errors import InvalidInput
from hybridplan.robot import puma560_link_boxes
from hybridplan.trajectory.spline import build_batch

ROBOT = hp.puma560()
LIMITS = paper.limits()
VIA = paper.via()
VIA_C, OBSTACLES_C = paper.obstacle_scene("c")
SMALL = hp.SwarmConfig(size=20, repository=20, iterations=6)


def config(seed: int = 0, swarm: hp.SwarmConfig = SMALL, workers: int | None = None):
    return hp.PlannerConfig(
        swarm=swarm, seed=seed, interval_bounds=paper.INTERVAL_BOUNDS, workers=workers
    )


def where(on: object) -> tuple[int | None, object]:
    """``(config.workers, executor)`` for ``on``: a number of processes goes in the
    configuration, an executor or a Dask client is passed to plan()."""
    return (on, None) if isinstance(on, int) else (None, on)


def plan_c(seed: int = 0, on: object = None, swarm: hp.SwarmConfig = SMALL):
    workers, executor = where(on)
    cfg = config(seed, swarm, workers)
    return hp.plan(VIA_C, OBSTACLES_C, limits=LIMITS, config=cfg, executor=executor)


def assert_same_plan(a: hp.PlanResult, b: hp.PlanResult) -> None:
    for name in ("intervals", "objectives", "violation", "clearance"):
        assert np.array_equal(getattr(a.front, name), getattr(b.front, name)), name
    assert a.selected == b.selected
    assert a.evaluations == b.evaluations
    for f in fields(a.history):
        assert np.array_equal(getattr(a.history, f.name), getattr(b.history, f.name)), f.name


def assert_same_evaluation(a: hp.Evaluation, b: hp.Evaluation) -> None:
    for f in fields(hp.Evaluation):
        x, y = getattr(a, f.name), getattr(b, f.name)
        assert x.shape == y.shape, f.name
        assert np.array_equal(x, y, equal_nan=True), f.name


def make_problem() -> hp.TrajectoryProblem:
    """Scene (c) as plan() builds it on its defaults (benchmarks/compare_moo.py)."""
    defaults = hp.PlannerConfig()
    checker = hp.CollisionChecker(
        ROBOT,
        OBSTACLES_C,
        puma560_link_boxes(),
        defaults.collision_resolution,
        defaults.self_collision,
    )
    limits = LIMITS if LIMITS.position is not None else LIMITS.with_position(ROBOT.position_limits)
    return hp.TrajectoryProblem(
        VIA_C, limits, paper.INTERVAL_BOUNDS, defaults.virtual_points, collision=checker
    )


class RecordingThreadPool(ThreadPoolExecutor):
    """A thread pool that records the rows of every batch chunk submitted to it."""

    def __init__(self, max_workers: int) -> None:
        super().__init__(max_workers)
        self.rows: list[int] = []

    def submit(self, fn, /, *args, **kwargs):
        arrays = [a for a in args if isinstance(a, np.ndarray)]
        self.rows.append(arrays[0].shape[0] if arrays else -1)
        return super().submit(fn, *args, **kwargs)


@pytest.fixture(scope="module")
def problem() -> hp.TrajectoryProblem:
    return make_problem()


@pytest.fixture(scope="module")
def batch(problem) -> np.ndarray:
    """60 random interval vectors of scene (c): most collide, some clear the obstacles."""
    rng = np.random.default_rng(7)
    X = rng.uniform(problem.lower, problem.upper, (60, problem.n_var))
    ev = problem.evaluate(X)
    assert np.any(ev.collision > 0) and np.any(ev.clearance > 0)
    assert np.all((ev.collision > 0) == (ev.clearance <= 0))
    return X


@pytest.fixture(scope="module")
def serial_c() -> hp.PlanResult:
    result = plan_c(seed=0)
    assert result.success
    return result


# --------------------------------------------------------------------------- evaluations


def test_evaluation_does_not_depend_on_the_batch(problem, batch):
    whole = problem.evaluate(batch)
    m = batch.shape[0]
    rng = np.random.default_rng(11)
    splits = [
        [0, m // 2, m],
        [0, 1, 2, 17, 40, m - 1, m],
        [0, *sorted(rng.choice(np.arange(1, m), 9, replace=False).tolist()), m],
        list(range(m + 1)),  # every candidate alone
    ]
    for cuts in splits:
        parts = [problem.evaluate(batch[a:b]) for a, b in zip(cuts[:-1], cuts[1:])]
        assert_same_evaluation(hp.Evaluation.concatenate(parts), whole)
    reverse = np.arange(m)[::-1]
    assert_same_evaluation(problem.evaluate(batch[reverse]).take(reverse), whole)
    shuffled = rng.permutation(m)
    back = np.argsort(shuffled)
    assert_same_evaluation(problem.evaluate(batch[shuffled]).take(back), whole)
    # The same batch once more on the same (now warm) problem, and on a fresh one.
    assert_same_evaluation(problem.evaluate(batch), whole)
    assert_same_evaluation(make_problem().evaluate(batch), whole)


def test_pickled_problem_and_checker_give_the_same_values(problem, batch):
    checker = problem.collision
    copy = pickle.loads(pickle.dumps(checker))
    assert isinstance(copy, hp.CollisionChecker) and copy is not checker
    assert len(copy.parts) == len(checker.parts) and len(copy.links) == len(checker.links)
    built = build_batch(batch, problem.via, np.zeros((2, 3, ROBOT.dof)), "free")
    for stop in (np.inf, 0.0):
        a = checker.clearance(built.coeffs, built.intervals, stop_above=stop).certified
        b = copy.clearance(built.coeffs, built.intervals, stop_above=stop).certified
        assert np.array_equal(a, b)
    # Configurations in collision and clear of it.
    rng = np.random.default_rng(5)
    Q = rng.uniform(-np.pi, np.pi, (40, ROBOT.dof))
    da, db = checker.distances(Q), copy.distances(Q)
    assert np.any(da.distance < 0) and np.any(da.distance > 0)
    for f in fields(da):
        assert np.array_equal(getattr(da, f.name), getattr(db, f.name), equal_nan=True), f.name
    restored = pickle.loads(pickle.dumps(problem))
    assert_same_evaluation(restored.evaluate(batch), problem.evaluate(batch))


def test_concatenate_keeps_rows_in_order_and_rejects_an_empty_list(problem, batch):
    with pytest.raises(InvalidInput, match="at least one"):
        hp.Evaluation.concatenate([])
    ev = problem.evaluate(batch[:5])
    joined = hp.Evaluation.concatenate([ev.take([3, 4]), ev.take([0, 1, 2])])
    assert_same_evaluation(joined, ev.take([3, 4, 0, 1, 2]))


# --------------------------------------------------------------------------- where a plan runs


@pytest.mark.parametrize("value", [0, -1, True, False, 2.5, "2", object(), [2]])
def test_invalid_workers_are_rejected_with_what_was_expected(value):
    with pytest.raises(InvalidInput) as info:
        hp.PlannerConfig(workers=value)
    message = str(info.value)
    assert "workers" in message and "processes >= 1" in message and repr(value) in message


@pytest.mark.parametrize("value", [0, -1, True, 2.5, "2", object(), [2]])
def test_invalid_executors_are_rejected_with_what_was_expected(value):
    for run in (
        lambda: hp.plan(VIA, limits=LIMITS, config=config(), executor=value),
        lambda: hp.plan_many([{"via": VIA, "limits": LIMITS}], executor=value),
    ):
        with pytest.raises(InvalidInput) as info:
            run()
        message = str(info.value)
        assert "executor" in message and "Executor" in message and "Client" in message
        assert repr(value) in message


def test_a_number_of_processes_goes_in_the_configuration():
    with pytest.raises(InvalidInput, match=r"PlannerConfig\(workers=...\)"):
        hp.plan(VIA, limits=LIMITS, config=config(), executor=2)


def test_workers_and_an_executor_together_are_refused():
    with ThreadPoolExecutor(1) as pool, pytest.raises(InvalidInput, match="drop one"):
        hp.plan(VIA, limits=LIMITS, config=config(workers=2), executor=pool)


def test_valid_workers_are_accepted():
    for value in (None, 1, 3, np.int64(2)):
        assert hp.PlannerConfig(workers=value).workers is value


def test_process_pool_started_by_plan_gives_the_serial_front(serial_c):
    before = set(multiprocessing.active_children())
    assert_same_plan(plan_c(seed=0, on=2), serial_c)
    # The pool plan() started is shut down: no worker process is left behind.
    assert set(multiprocessing.active_children()) <= before


def test_callers_thread_pool_gives_the_serial_front_and_stays_usable(serial_c):
    with RecordingThreadPool(2) as pool:
        result = plan_c(seed=0, on=pool)
        assert_same_plan(result, serial_c)
        # Every batch went to the pool, split in two contiguous halves.
        batches = SMALL.iterations + 1
        assert pool.rows == [SMALL.size // 2] * (2 * batches)
        assert sum(pool.rows) == result.evaluations
        assert pool.submit(pow, 2, 5).result() == 32  # not shut down by plan()


def test_parallel_front_differs_with_the_seed(serial_c):
    # The equality tests above are not vacuous: another seed gives another front.
    other = plan_c(seed=1, on=2)
    assert not np.array_equal(other.front.objectives, serial_c.front.objectives)


# --------------------------------------------------------------------------- refinement

REFINE_ALL = hp.RefineConfig(members="all", fill_gaps=2)


def plan_refined(on: object = None, callback=None) -> hp.PlanResult:
    """The obstacle-free benchmark, every member refined (about 25 solves)."""
    workers, executor = where(on)
    cfg = replace(config(0, workers=workers), refine=REFINE_ALL)
    return hp.plan(VIA, limits=LIMITS, config=cfg, executor=executor, refine_callback=callback)


def assert_same_refinements(a: hp.PlanResult, b: hp.PlanResult) -> None:
    assert len(a.refinements) == len(b.refinements)
    for x, y in zip(a.refinements, b.refinements):
        for f in fields(x):
            if f.name != "seconds":  # wall time where the solve ran
                assert np.array_equal(getattr(x, f.name), getattr(y, f.name)), f.name


@pytest.fixture(scope="module")
def serial_refined() -> hp.PlanResult:
    seen = []
    result = plan_refined(callback=seen.append)
    # Every member, the two anchors and the gap fillers were solved, and some were accepted.
    assert len(result.refinements) == len(result.swarm_front) + 2 + 2
    assert seen == list(result.refinements)
    assert any(r.accepted for r in result.refinements)
    return result


def test_refinement_on_a_process_pool_gives_the_serial_refined_front(serial_refined):
    seen = []
    result = plan_refined(on=2, callback=seen.append)
    assert_same_plan(result, serial_refined)
    assert_same_refinements(result, serial_refined)
    # Progress arrives in this process, once per solve (the pool's in completion order).
    assert sorted(map(id, seen)) == sorted(map(id, result.refinements))


def test_refinement_jobs_go_to_a_callers_pool(serial_refined):
    with RecordingThreadPool(2) as pool:
        result = plan_refined(on=pool)
    assert_same_plan(result, serial_refined)
    assert_same_refinements(result, serial_refined)
    # One call per member solve and anchor (a job, not a batch: recorded as -1); the gap
    # fillers, placed by the front before them, stay in this process.
    assert pool.rows.count(-1) == len(serial_refined.swarm_front) + 2


def test_refinement_with_obstacles_on_a_pool_gives_the_serial_result():
    # Scene (a): its selected member is refined in about a second (distance constraints
    # through coal in the worker's rebuilt collision checker).
    via, obstacles = paper.obstacle_scene("a")
    cfg = replace(config(0, workers=2), refine="selected")
    on_pool = hp.plan(via, obstacles, limits=LIMITS, config=cfg)
    serial = hp.plan(via, obstacles, limits=LIMITS, config=replace(cfg, workers=None))
    assert len(serial.refinements) == 1 and serial.refinements[0].accepted
    assert_same_plan(on_pool, serial)
    assert_same_refinements(on_pool, serial)


def test_each_worker_thread_builds_its_refiner_once(monkeypatch, serial_refined):
    from hybridplan.execution import workers

    built = []

    class CountingRefiner(hp.Refiner):
        def __init__(self, *args, **kwargs):
            built.append(threading.get_ident())
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(workers, "Refiner", CountingRefiner)
    with ThreadPoolExecutor(8) as pool:
        result = plan_refined(on=pool)
    assert_same_refinements(result, serial_refined)
    # More threads than problems kept per process: each still keeps its own copies for the run.
    assert len(set(built)) > 4
    assert len(built) == len(set(built))


def test_workers_reject_a_refiner_of_another_problem_and_pass_errors_on(problem):
    from hybridplan.execution.workers import workers

    with ThreadPoolExecutor(1) as pool, workers(problem, pool) as on_pool:
        with pytest.raises(InvalidInput, match="another problem"):
            on_pool.run_jobs(hp.Refiner(make_problem()), [])
        # A job that fails in its worker raises here, as it would serially.
        with pytest.raises(InvalidInput, match="refinement job"):
            on_pool.run_jobs(hp.Refiner(problem), [("shrink", problem.upper)])  # type: ignore


# --------------------------------------------------------------------------- plan_many

BAD_VIA = np.zeros((3, 5))  # the PUMA560 has 6 joints


def mapping_tasks() -> list[dict]:
    return [
        {"name": "free-1", "via": VIA, "limits": LIMITS, "config": config(1)},
        {"name": "scene-c-2", "via": VIA_C, "obstacles": OBSTACLES_C, "limits": LIMITS,
         "config": config(2)},
        {"name": "bad", "via": BAD_VIA, "limits": LIMITS, "config": config(3)},
        {"via": VIA, "limits": LIMITS, "config": config(4)},  # unnamed
    ]  # fmt: skip


@pytest.fixture(scope="module")
def direct() -> list[hp.PlanResult | None]:
    """What plan() gives for each of mapping_tasks() (None for the failing one)."""
    out = []
    for task in mapping_tasks():
        kwargs = {k: v for k, v in task.items() if k != "name"}
        if task.get("name") == "bad":
            with pytest.raises(InvalidInput):
                hp.plan(**kwargs)
            out.append(None)
        else:
            out.append(hp.plan(**kwargs))
    return out


def check_mapping_results(results, calls, direct) -> None:
    assert [r.name for r in results] == ["free-1", "scene-c-2", "bad", "task 3"]
    assert all(isinstance(r, hp.TaskResult) for r in results)
    for r, expected in zip(results, direct):
        if expected is None:
            assert not r.ok and r.result is None
            assert isinstance(r.error, InvalidInput)
            assert "6 joints" in str(r.error)
            assert "InvalidInput" in r.traceback and "Traceback" in r.traceback
            with pytest.raises(InvalidInput, match="6 joints"):
                r.unwrap()
        else:
            assert r.ok and r.error is None and r.traceback == ""
            assert r.unwrap() is r.result
            assert_same_plan(r.result, expected)
            assert r.seconds > 0
    # One callback per task, with the task's own result.
    assert sorted(i for i, _ in calls) == list(range(len(results)))
    for i, task_result in calls:
        assert task_result.name == results[i].name and task_result.ok == results[i].ok


def test_plan_many_serial_keeps_order_and_the_error_in_its_slot(direct):
    calls = []
    results = hp.plan_many(mapping_tasks(), callback=lambda i, r: calls.append((i, r)))
    check_mapping_results(results, calls, direct)
    assert [i for i, _ in calls] == [0, 1, 2, 3]  # serial: in order
    assert all(task_result is results[i] for i, task_result in calls)


def test_plan_many_on_a_callers_process_pool(direct):
    calls = []
    with ProcessPoolExecutor(2) as pool:
        results = hp.plan_many(
            mapping_tasks(), executor=pool, callback=lambda i, r: calls.append((i, r))
        )
        assert pool.submit(pow, 3, 2).result() == 9  # still usable
    check_mapping_results(results, calls, direct)


def test_plan_many_on_a_pool_it_starts(direct):
    calls = []
    before = set(multiprocessing.active_children())
    results = hp.plan_many(mapping_tasks(), executor=2, callback=lambda i, r: calls.append((i, r)))
    check_mapping_results(results, calls, direct)
    assert set(multiprocessing.active_children()) <= before


def test_plan_many_reports_bad_keyword_arguments_in_the_slot():
    task = {"name": "typo", "via": VIA, "limits": LIMITS, "confg": config(0)}
    (result,) = hp.plan_many([task])
    assert not result.ok and isinstance(result.error, TypeError)
    assert "confg" in str(result.error) and result.traceback


def test_plan_many_reports_a_task_that_cannot_reach_its_worker():
    iterations = []
    good = {"name": "good", "via": VIA, "limits": LIMITS, "config": config(0)}
    # A lambda does not pickle: fine in this process, it cannot be sent to a worker process.
    local = {**good, "name": "local", "callback": lambda info: iterations.append(info)}
    serial = hp.plan_many([good, local])
    assert all(r.ok for r in serial)
    assert len(iterations) == SMALL.iterations + 1  # the initial swarm, then each iteration
    results = hp.plan_many([good, local, good], executor=2)
    assert [r.ok for r in results] == [True, False, True]
    assert isinstance(results[1].error, Exception) and "lambda" in str(results[1].error)
    assert results[1].traceback and results[1].result is None
    for r in (results[0], results[2]):
        assert_same_plan(r.result, serial[0].result)


@pytest.mark.parametrize(
    "tasks",
    [
        42,
        None,
        "examples/scenarios/paper.toml",
        {"via": VIA, "limits": LIMITS},
        (t for t in [{"via": VIA, "limits": LIMITS}]),
        [{"via": VIA, "limits": LIMITS}, 42],
        [{"via": VIA, "limits": LIMITS}, None],
    ],
    ids=["int", "none", "str", "mapping", "generator", "int-element", "none-element"],
)
def test_plan_many_rejects_bad_tasks_before_running_any(tasks):
    calls = []
    with RecordingThreadPool(1) as pool:
        with pytest.raises(InvalidInput, match="task") as info:
            hp.plan_many(tasks, executor=pool, callback=lambda i, r: calls.append(i))
        assert pool.rows == []
    with pytest.raises(InvalidInput, match="task"):
        hp.plan_many(tasks, callback=lambda i, r: calls.append(i))  # serial
    assert calls == []
    if isinstance(tasks, list):
        assert "tasks[1]" in str(info.value) and type(tasks[1]).__name__ in str(info.value)


def test_plan_many_of_nothing():
    assert hp.plan_many([]) == []
    assert hp.plan_many((), executor=1) == []


# --------------------------------------------------------------------------- scenarios


def small_scenario_file(source: Path, target: Path) -> Path:
    """``source`` with a small swarm and no refinement (the shipped files are the paper's)."""
    text = source.read_text()
    text = re.sub(r"(?m)^size = \d+", f"size = {SMALL.size}", text)
    text = re.sub(r"(?m)^repository = \d+", f"repository = {SMALL.repository}", text)
    text = re.sub(r"(?m)^iterations = \d+", f"iterations = {SMALL.iterations}", text)
    text = re.sub(r'(?m)^refine = "\w+"', 'refine = "none"', text)
    target.write_text(text)
    return target


@pytest.fixture(scope="module")
def scenario_tasks(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("scenarios")
    paper_scenario = hp.load_scenario(SCENARIOS / "paper.toml")
    assert is_dataclass(paper_scenario)
    small_config = replace(paper_scenario.config, swarm=SMALL, refine="none")
    small = replace(paper_scenario, config=small_config)
    scene_c = small_scenario_file(SCENARIOS / "scene_c.toml", tmp / "scene_c_small.toml")
    loaded = hp.load_scenario(scene_c)
    assert loaded.config.swarm == SMALL and loaded.config.refinement is None
    assert len(loaded.obstacles) == 3
    broken = tmp / "broken.toml"
    broken.write_text("[scenario\nname = 'x'\n")
    missing = tmp / "does_not_exist.toml"
    tasks = [small, str(missing), scene_c, broken]
    expected = [
        hp.plan(small.via, limits=small.limits, robot=small.robot, config=small.config),
        FileNotFoundError,
        hp.plan(loaded.via, loaded.obstacles, limits=loaded.limits, config=loaded.config),
        hp.ScenarioError,
    ]
    return tasks, expected


@pytest.mark.parametrize("executor", [None, 2], ids=["serial", "pool"])
def test_plan_many_with_scenarios_and_files(scenario_tasks, executor):
    tasks, expected = scenario_tasks
    # What load_scenario raises for the two bad files, here.
    for task, error in zip(tasks, expected):
        if isinstance(error, type):
            with pytest.raises(error):
                hp.load_scenario(task)
    results = hp.plan_many(tasks, executor=executor)
    assert [r.name for r in results] == ["paper", os.fspath(tasks[1]), str(tasks[2]), str(tasks[3])]
    for r, exp in zip(results, expected):
        if isinstance(exp, type):
            assert not r.ok and isinstance(r.error, exp) and r.result is None
            assert r.traceback
        else:
            assert r.ok, r.traceback
            assert_same_plan(r.result, exp)
    assert isinstance(results[1].error, OSError)
    assert "does_not_exist.toml" in str(results[1].error)
    assert "invalid TOML" in str(results[3].error)


# --------------------------------------------------------------------------- Dask


def local_cluster():
    distributed = pytest.importorskip("distributed")
    with warnings.catch_warnings():
        # Even without a dashboard the scheduler serves HTTP, on 8787 unless another cluster
        # of the shared machine has it (then on a free port, with a warning).
        warnings.filterwarnings("ignore", "Port .* is already in use", UserWarning)
        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        )
    return cluster, distributed.Client(cluster)


def test_plan_many_survives_a_killed_dask_worker():
    fast = {"name": "fast", "via": VIA, "limits": LIMITS, "config": config(0)}
    slow_swarm = hp.SwarmConfig(size=30, repository=30, iterations=12)
    slow = [
        {"name": f"slow-{s}", "via": VIA_C, "obstacles": OBSTACLES_C, "limits": LIMITS,
         "config": config(s, slow_swarm)}
        for s in (1, 2, 3)
    ]  # fmt: skip
    tasks = [fast, *slow]
    expected = [hp.plan(**{k: v for k, v in t.items() if k != "name"}) for t in tasks]
    cluster, client = local_cluster()
    killed = []

    def kill_a_busy_worker(index, task_result):
        if killed:
            return
        busy = [address for address, keys in client.processing().items() if keys]
        if not busy:
            return  # nothing running at this moment: try at the next task's end
        pids = client.run(os.getpid)
        victim = busy[0]
        os.kill(pids[victim], signal.SIGKILL)
        killed.append((index, victim, pids[victim]))

    try:
        results = hp.plan_many(tasks, executor=client, callback=kill_a_busy_worker)
    finally:
        client.close()
        cluster.close()
    assert killed, "no worker was busy when a task ended: nothing was killed"
    assert [r.name for r in results] == [t["name"] for t in tasks]
    for r, exp in zip(results, expected):
        assert r.ok, r.traceback
        assert_same_plan(r.result, exp)


@pytest.fixture(scope="module")
def dask_client():
    cluster, client = local_cluster()
    yield client
    client.close()
    cluster.close()


def test_dask_client_gives_the_serial_front(dask_client, serial_c):
    assert_same_plan(plan_c(seed=0, on=dask_client), serial_c)
    # distributed's executor interface to the same cluster works as well.
    assert_same_plan(plan_c(seed=0, on=dask_client.get_executor()), serial_c)


def test_refinement_on_dask_gives_the_serial_refined_front(dask_client, serial_refined):
    result = plan_refined(on=dask_client)
    assert_same_plan(result, serial_refined)
    assert_same_refinements(result, serial_refined)


def test_plan_many_on_dask_matches_serial(dask_client, direct):
    calls = []
    results = hp.plan_many(
        mapping_tasks(), executor=dask_client, callback=lambda i, r: calls.append((i, r))
    )
    check_mapping_results(results, calls, direct)


def test_a_result_keeps_its_settings_and_pickles_without_the_executor(serial_c):
    with ThreadPoolExecutor(2) as pool:
        on_pool = plan_c(seed=0, on=pool)
    assert on_pool.config.workers is None  # the executor was an argument, not a setting
    assert_same_plan(pickle.loads(pickle.dumps(on_pool)), serial_c)
    assert plan_c(seed=0, on=2).config.workers == 2


def test_a_task_asking_for_its_own_pool_runs_on_a_dask_worker(dask_client, serial_c):
    # Dask's worker processes are daemonic and cannot start a pool: on an executor the task's
    # swarm runs serially in its worker, with the same front.
    task = dict(via=VIA_C, obstacles=OBSTACLES_C, limits=LIMITS, config=config(0, workers=2))
    (result,) = hp.plan_many([task], executor=dask_client)
    assert result.ok, result.traceback
    assert_same_plan(result.result, serial_c)
