"""Scaling study: wall time and evaluations per second as the task grows.

    python benchmarks/scaling.py            # via-points 4, 8, 16, 32; obstacles 1, 3, 10, 30
    python benchmarks/scaling.py --quick    # smoke version for CI

Via-points: the PUMA560 with the paper's limits through ``n`` via-points (a seeded random walk
of at most 40 deg per joint between neighbours, inside |q| <= 150 deg), default swarm, no
refinement. Obstacles: scene (c)'s via-points among ``k`` spheres of radius 4 cm placed at seeded
random points of the workspace that keep every via configuration at least 5 cm clear. Both
tables also give the evaluation rate of one batch of 100 candidates near the final front,
measured apart from the run. Not a test.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_core import median_time  # the same timing helper, side by side in benchmarks/

import hybridplan as hp
from hybridplan import paper
from hybridplan.collision import CollisionChecker
from hybridplan.robot import puma560_link_boxes


def random_via(n: int, rng: np.random.Generator) -> np.ndarray:
    steps = rng.uniform(-40.0, 40.0, (n - 1, 6))
    via = np.vstack([np.zeros((1, 6)), steps]).cumsum(axis=0) + paper.VIA_DEG[0]
    return np.deg2rad(np.clip(via, -150.0, 150.0))


def random_spheres(k: int, via: np.ndarray, rng: np.random.Generator) -> list[hp.Sphere]:
    robot, links = hp.puma560(), puma560_link_boxes()
    spheres: list[hp.Sphere] = []
    while len(spheres) < k:
        centre = rng.uniform([-0.8, -0.8, -0.5], [0.8, 0.8, 0.8])
        candidate = hp.Sphere(radius=0.04, center=centre)
        checker = CollisionChecker(robot, [candidate], links)
        if checker.distances(via).distance.min() > 0.05:
            spheres.append(candidate)
    return spheres


def batch_rate(problem: hp.TrajectoryProblem, front: np.ndarray, repeats: int) -> float:
    rng = np.random.default_rng(0)
    X = front[rng.integers(0, len(front), 100)] * rng.uniform(0.9, 1.1, (100, front.shape[1]))
    X = np.clip(X, problem.lower, problem.upper)
    return 100 / median_time(lambda: problem.evaluate(X), repeats)


def row(label: str, via: np.ndarray, obstacles: list, swarm: hp.SwarmConfig, repeats: int) -> None:
    config = hp.PlannerConfig(swarm=swarm, interval_bounds=paper.INTERVAL_BOUNDS)
    start = time.perf_counter()
    result = hp.plan(via, obstacles, limits=paper.limits(), config=config)
    wall = time.perf_counter() - start
    checker = CollisionChecker(hp.puma560(), obstacles, puma560_link_boxes()) if obstacles else None
    problem = hp.TrajectoryProblem(via, paper.limits(), paper.INTERVAL_BOUNDS, collision=checker)
    rate = batch_rate(problem, result.front.intervals, repeats)
    feasible = int(np.sum(result.front.violation == 0))
    print(
        f"{label:>10} {problem.n_var:>6} {wall:>9.2f} {result.evaluations / wall:>10,.0f} "
        f"{rate:>12,.0f} {feasible:>9} {result.metrics.min_time:>9.3f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny settings (CI smoke run)")
    args = parser.parse_args()
    if args.quick:
        swarm, counts, obstacle_counts, repeats = (
            hp.SwarmConfig(size=10, iterations=3, repository=10),
            (4, 8),
            (1, 3),
            1,
        )
    else:
        swarm, counts, obstacle_counts, repeats = (
            hp.SwarmConfig(),
            (4, 8, 16, 32),
            (1, 3, 10, 30),
            5,
        )
    header = (
        f"{'':>10} {'n_var':>6} {'wall s':>9} {'evals/s':>10} {'batch ev/s':>12} "
        f"{'feasible':>9} {'min T s':>9}"
    )
    print(f"\nVia-points (swarm {swarm.size} x {swarm.iterations}, no obstacles, no refinement)")
    print(header)
    for n in counts:
        row(f"{n} via", random_via(n, np.random.default_rng(n)), [], swarm, repeats)
    via = np.vstack([paper.via()[:-1], np.deg2rad(paper.SCENE_C_END_DEG)])
    print(
        f"\nObstacles (scene (c)'s via-points, spheres of 4 cm, swarm {swarm.size} x "
        f"{swarm.iterations}, no refinement)"
    )
    print(header)
    for k in obstacle_counts:
        spheres = random_spheres(k, via, np.random.default_rng(k))
        row(f"{k} obst", via, spheres, swarm, repeats)


if __name__ == "__main__":
    main()
