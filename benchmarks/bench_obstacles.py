"""Obstacle benchmark: evaluation rate with and without obstacles, culling, full scene runs.

    python benchmarks/bench_obstacles.py            # full: 3 seeds of each scene, 100 x 50
    python benchmarks/bench_obstacles.py --quick    # smoke version for CI

Prints medians of repeated measurements taken side by side in one process. Not a test.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from bench_core import median_time  # the same timing helper, side by side in benchmarks/

import hybridplan as hp
from hybridplan import paper
from hybridplan.collision import CollisionChecker
from hybridplan.robot import puma560_link_boxes
from hybridplan.trajectory.spline import build_batch


def evaluation_rates(scene: str, repeats: int) -> None:
    via, obstacles = paper.obstacle_scene(scene)
    robot = hp.puma560()
    links = puma560_link_boxes()
    checker = CollisionChecker(robot, obstacles, links)
    plain = hp.TrajectoryProblem(via, paper.limits())
    guarded = hp.TrajectoryProblem(via, paper.limits(), collision=checker)
    # Candidates like the swarm's late iterations: the final front of a plan, perturbed.
    front = hp.plan(via, obstacles, limits=paper.limits()).front.intervals
    rng = np.random.default_rng(0)
    X = np.clip(front[rng.integers(0, len(front), 100)] * rng.uniform(0.9, 1.1, (100, 5)), 0.05, 5)
    t_plain = median_time(lambda: plain.evaluate(X), repeats)
    t_guard = median_time(lambda: guarded.evaluate(X), repeats)
    built = build_batch(X, via, np.zeros((2, 3, 6)), "free")
    found = checker.clearance(built.coeffs, built.intervals, stop_above=0.0)
    pairs = found.samples * len(links) * len(checker.parts)
    print(
        f"scene {scene} ({len(checker.parts)} obstacle parts), batch of 100 near-front candidates:"
    )
    print(
        f"  evaluations per second: without obstacles {100 / t_plain:,.0f}, with obstacles "
        f"{100 / t_guard:,.0f} ({t_guard / t_plain:.1f}x the time)"
    )
    print(
        f"  per candidate (swarm mode, stop at the margin): {np.median(found.samples):.0f} "
        f"samples, {np.median(found.gjk):.0f} GJK calls (median); pairs decided by the bounds "
        f"without GJK: {100 * (1 - found.gjk.sum() / pairs.sum()):.1f} %"
    )


def full_runs(scene: str, seeds: list[int], swarm: hp.SwarmConfig) -> None:
    via, obstacles = paper.obstacle_scene(scene)
    print(f"scene {scene}: full run (swarm {swarm.size} x {swarm.iterations}), seeds {seeds}")
    header = ("seed", "wall s", "feasible", "min T s", "clear mm", "success")
    print(" ".join(f"{h:>9}" for h in header))
    walls = []
    for seed in seeds:
        start = time.perf_counter()
        r = hp.plan(via, obstacles, limits=paper.limits(), config=hp.PlannerConfig(swarm, seed))
        wall = time.perf_counter() - start
        walls.append(wall)
        feasible = int(np.sum(r.front.violation == 0))
        print(
            f"{seed:>9} {wall:>9.2f} {feasible:>9} {r.metrics.min_time:>9.3f} "
            f"{1000 * r.clearance:>9.2f} {r.success!s:>9}"
        )
    print(f"  median wall time {statistics.median(walls):.2f} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny settings (CI smoke run)")
    args = parser.parse_args(argv)
    if args.quick:
        full_runs("a", [0], hp.SwarmConfig(size=20, repository=20, iterations=5))
        return 0
    evaluation_rates("c", repeats=7)
    for scene in ("a", "b", "c"):
        full_runs(scene, [0, 1, 2], hp.SwarmConfig())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
