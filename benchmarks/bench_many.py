"""Throughput of many planning tasks, and of one large swarm, on this machine's workers.

    python benchmarks/bench_many.py            # 8 tasks; serial, process pool, LocalCluster
    python benchmarks/bench_many.py --quick    # smoke version for CI (tiny settings)

Part 1, many tasks: ``plan_many`` on the same task list (the three obstacle scenes (a), (b),
(c) in turn, each with its own seed, a reduced swarm and no refinement) run serially in this
process, on a ``ProcessPoolExecutor`` and on a Dask ``LocalCluster`` of processes, ``--workers``
each. Per mode: wall time, tasks per second, speed-up over serial, and the overhead per task,
``(wall * workers - sum of the tasks' own seconds) / tasks``: what a task costs beyond its
planning (shipping the task and its result, scheduling, idle workers at the end). Pool and
cluster start-up are timed apart. Every mode's fronts are checked to equal the serial ones.

Part 2, one large swarm: scene (c) on the default swarm (100 x 50) with
``PlannerConfig(workers=...)`` or ``plan(executor=client)``: serial, the process pool, the Dask
cluster; the swarm stage's wall time and whether the front equals the serial one.

Part 3, the refinement on workers: every member refined (``refine="all"``: each member's solve
and the two anchors one call per worker, the gap fillers in this process) on the obstacle-free
benchmark (default swarm) and on scene (c) (swarm 50 x 20); serial, the process pool, the Dask
cluster; the refinement stage's wall time and whether the refined front and every solve's record
equal the serial ones.

Needs ``pip install ".[dask]"``. Not a test.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import hybridplan as hp
from hybridplan import paper

try:
    from distributed import Client, LocalCluster
except ImportError:  # pragma: no cover - the message is the point
    raise SystemExit('bench_many.py needs Dask: python -m pip install ".[dask]"') from None


def tasks(count: int, swarm: hp.SwarmConfig) -> list[dict]:
    out = []
    for i in range(count):
        scene = "abc"[i % 3]
        via, obstacles = paper.obstacle_scene(scene)
        config = hp.PlannerConfig(swarm=swarm, seed=i, interval_bounds=paper.INTERVAL_BOUNDS)
        out.append(
            dict(
                name=f"scene {scene} seed {i}",
                via=via,
                obstacles=obstacles,
                limits=paper.limits(),
                config=config,
            )
        )
    return out


def same_fronts(a: hp.PlanResult, b: hp.PlanResult) -> bool:
    return all(
        np.array_equal(getattr(a.front, name), getattr(b.front, name))
        for name in ("intervals", "objectives", "violation", "clearance")
    )


def many_row(label: str, results: list[hp.TaskResult], wall: float, workers: int, serial) -> dict:
    failed = [r for r in results if not r.ok]
    if failed:
        raise SystemExit(f"{label}: {failed[0].name} failed: {failed[0].error!r}")
    own = sum(r.seconds for r in results)
    n = len(results)
    return dict(
        mode=label,
        workers=workers,
        wall=wall,
        rate=n / wall,
        speedup=(serial["wall"] / wall) if serial else 1.0,
        task=statistics.median(r.seconds for r in results),
        overhead=(wall * workers - own) / n,
        same=all(same_fronts(r.result, s.result) for r, s in zip(results, serial["results"]))
        if serial
        else True,
        results=results,
    )


def print_many(rows: list[dict], startup: dict[str, float], n: int) -> None:
    print(f"\nPart 1: {n} tasks through plan_many")
    header = (
        f"{'mode':<22} {'workers':>7} {'wall s':>8} {'tasks/s':>8} {'speed-up':>8} "
        f"{'task s (median)':>15} {'overhead s/task':>15} {'start s':>8} {'same fronts':>11}"
    )
    print(header)
    print("-" * len(header))
    for r in rows:
        start = startup.get(r["mode"], 0.0)
        print(
            f"{r['mode']:<22} {r['workers']:>7} {r['wall']:>8.2f} {r['rate']:>8.3f} "
            f"{r['speedup']:>8.2f} {r['task']:>15.2f} {r['overhead']:>15.3f} {start:>8.2f} "
            f"{'yes' if r['same'] else 'NO':>11}"
        )


def run_on(config: hp.PlannerConfig, on: object) -> tuple[hp.PlannerConfig, object]:
    """``(config, executor)`` for running on ``on``: a number of processes goes in the
    configuration, a Dask client is passed to plan()."""
    if isinstance(on, int):
        return dataclasses.replace(config, workers=on), None
    return config, on


def swarm_row(
    label: str, config: hp.PlannerConfig, on: object, reference: hp.PlanResult | None
) -> dict:
    via, obstacles = paper.obstacle_scene("c")
    config, executor = run_on(config, on)
    start = time.perf_counter()
    result = hp.plan(via, obstacles, limits=paper.limits(), config=config, executor=executor)
    wall = time.perf_counter() - start
    return dict(
        mode=label,
        wall=wall,
        swarm=result.timings["swarm"],
        evaluations=result.evaluations,
        same=True if reference is None else same_fronts(result, reference),
        result=result,
    )


def print_swarm(rows: list[dict], swarm: hp.SwarmConfig) -> None:
    print(
        f"\nPart 2: one plan of scene (c), swarm {swarm.size} x {swarm.iterations}, "
        "PlannerConfig(workers=...) or plan(..., executor=client)"
    )
    header = (
        f"{'where':<22} {'plan s':>8} {'swarm s':>8} {'us/eval':>8} {'speed-up':>8} "
        f"{'same front':>10}"
    )
    print(header)
    print("-" * len(header))
    base = rows[0]["swarm"]
    for r in rows:
        print(
            f"{r['mode']:<22} {r['wall']:>8.2f} {r['swarm']:>8.2f} "
            f"{1e6 * r['swarm'] / r['evaluations']:>8.0f} {base / r['swarm']:>8.2f} "
            f"{'yes' if r['same'] else 'NO':>10}"
        )


def refine_row(
    label: str, scene: str, config: hp.PlannerConfig, on: object, reference: dict | None
) -> dict:
    via, obstacles = paper.via(), []
    if scene != "free":
        via, obstacles = paper.obstacle_scene(scene)
    config, executor = run_on(config, on)
    start = time.perf_counter()
    result = hp.plan(via, obstacles, limits=paper.limits(), config=config, executor=executor)
    wall = time.perf_counter() - start
    same = True
    if reference is not None:
        before = reference["result"]
        same = same_fronts(result, before) and all(
            np.array_equal(x.intervals, y.intervals) and x.status == y.status
            for x, y in zip(result.refinements, before.refinements, strict=True)
        )
    return dict(
        scene=scene,
        mode=label,
        wall=wall,
        swarm=result.timings["swarm"],
        refinement=result.timings["refinement"],
        solves=len(result.refinements),
        same=same,
        result=result,
    )


def print_refine(rows: list[dict]) -> None:
    print('\nPart 3: one plan, every member refined (refine="all"), on workers or Dask')
    header = (
        f"{'scene':<6} {'where':<22} {'solves':>6} {'plan s':>8} {'swarm s':>8} "
        f"{'refine s':>8} {'s/solve':>8} {'speed-up':>8} {'same':>5}"
    )
    print(header)
    print("-" * len(header))
    base = {}
    for r in rows:
        base.setdefault(r["scene"], r["refinement"])
        print(
            f"{r['scene']:<6} {r['mode']:<22} {r['solves']:>6} {r['wall']:>8.2f} "
            f"{r['swarm']:>8.2f} {r['refinement']:>8.2f} {r['refinement'] / r['solves']:>8.3f} "
            f"{base[r['scene']] / r['refinement']:>8.2f} {'yes' if r['same'] else 'NO':>5}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny settings (CI smoke run)")
    parser.add_argument("--tasks", type=int, default=8, help="tasks in part 1 (8)")
    parser.add_argument("--workers", type=int, default=2, help="workers per mode (2)")
    args = parser.parse_args()
    if args.quick:
        count, small, large = 2, hp.SwarmConfig(size=10, repository=10, iterations=2), None
        # (scene, swarm) of part 3
        refined = [("free", small), ("c", hp.SwarmConfig(size=6, repository=6, iterations=2))]
    else:
        count = args.tasks
        small = hp.SwarmConfig(size=50, repository=50, iterations=20)
        large = hp.SwarmConfig()
        refined = [("free", large), ("c", small)]
    workers = args.workers
    print(f"machine: {os.cpu_count()} cores; {workers} workers per parallel mode")
    task_list = tasks(count, small)

    rows, startup = [], {}
    start = time.perf_counter()
    results = hp.plan_many(task_list)
    serial = many_row("serial", results, time.perf_counter() - start, 1, None)
    rows.append(serial)

    start = time.perf_counter()
    pool = ProcessPoolExecutor(workers)
    pool.submit(int).result()  # the first worker is up
    startup["process pool"] = time.perf_counter() - start
    with pool:
        start = time.perf_counter()
        results = hp.plan_many(task_list, executor=pool)
        rows.append(many_row("process pool", results, time.perf_counter() - start, workers, serial))

        start = time.perf_counter()
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
        startup["dask LocalCluster"] = time.perf_counter() - start
        with cluster, client:
            start = time.perf_counter()
            results = hp.plan_many(task_list, executor=client)
            wall = time.perf_counter() - start
            rows.append(many_row("dask LocalCluster", results, wall, workers, serial))
            print_many(rows, startup, count)

            if large is not None:
                base = hp.PlannerConfig(swarm=large, interval_bounds=paper.INTERVAL_BOUNDS)
                swarm_rows = [swarm_row("None (serial)", base, None, None)]
                reference = swarm_rows[0]["result"]
                for label, on in ((f"{workers} processes", workers), ("dask client", client)):
                    swarm_rows.append(swarm_row(label, base, on, reference))
                print_swarm(swarm_rows, large)

            refine_rows = []
            for scene, swarm in refined:
                base = hp.PlannerConfig(
                    swarm=swarm, interval_bounds=paper.INTERVAL_BOUNDS, refine="all"
                )
                reference = refine_row("None (serial)", scene, base, None, None)
                refine_rows.append(reference)
                for label, on in ((f"{workers} processes", workers), ("dask client", client)):
                    refine_rows.append(refine_row(label, scene, base, on, reference))
            print_refine(refine_rows)
            rows.extend(refine_rows)
    if not all(r["same"] for r in rows):
        raise SystemExit("a parallel mode gave a different front from serial")


if __name__ == "__main__":
    main()
