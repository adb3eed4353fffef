"""Scaling study: wall time and evaluations per second as the task grows.

    python benchmarks/scaling.py            # via-points 4, 8, 16, 32; obstacles 1, 3, 10, 30;
                                            # broad phase 1 .. 1,000 obstacles
    python benchmarks/scaling.py --quick    # smoke version for CI

Via-points: the PUMA560 with the paper's limits through ``n`` via-points (a seeded random walk
of at most 40 deg per joint between neighbours, inside |q| <= 150 deg), default swarm, no
refinement. Obstacles: scene (c)'s via-points among ``k`` spheres of radius 4 cm placed at seeded
random points of the workspace that keep every via configuration at least 5 cm clear. Both
tables also give the evaluation rate of one batch of 100 candidates near the final front,
measured apart from the run. Broad phase: the certificate of one fixed batch of 100
trajectories among 1 to 1,000 spheres of 2 cm scattered through the workspace at least 3 cm
from every link box's bounding sphere along every trajectory, with the k-d tree broad phase and
with every pair bracketed (the broad phase below ``TREE_FROM`` obstacles), side by side. Not a
test.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_core import median_time
from scipy.spatial import cKDTree  # the same timing helper, side by side in benchmarks/

import hybridplan as hp
from hybridplan import paper
from hybridplan.collision import CollisionChecker, broadphase, certificate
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


def clear_field(
    count: int, checker: CollisionChecker, coeffs: np.ndarray, rng: np.random.Generator
) -> list[hp.Sphere]:
    """``count`` spheres of 2 cm, each at least 3 cm from every link box's bounding sphere at
    every one of 64 samples per span of the trajectories ``coeffs``."""
    m, n_spans = coeffs.shape[:2]
    x = np.linspace(0.0, 1.0, 64)
    cand, span = (
        np.repeat(np.arange(m), n_spans * x.size),
        np.tile(np.repeat(np.arange(n_spans), x.size), m),
    )
    Q = certificate.positions(coeffs, cand, span, np.tile(x, m * n_spans))
    _, centres = checker.link_frames(Q)
    trees = [cKDTree(centres[:, i]) for i in range(centres.shape[1])]
    reach = [box.bounding_radius + 0.02 + 0.03 for box in checker.links]
    out: list[hp.Sphere] = []
    while len(out) < count:
        points = rng.uniform([-0.9, -0.9, -0.6], [0.9, 0.9, 0.9], (4 * count, 3))
        ok = np.ones(len(points), bool)
        for tree, r in zip(trees, reach, strict=True):
            ok &= tree.query(points)[0] > r
        out.extend(hp.Sphere(radius=0.02, center=c) for c in points[ok][: count - len(out)])
    return out


def broad_phase(counts: tuple[int, ...], candidates: int, repeats: int) -> None:
    via = np.vstack([paper.via()[:-1], np.deg2rad(paper.SCENE_C_END_DEG)])
    plain = hp.plan(via, limits=paper.limits(), config=hp.PlannerConfig(seed=0))
    rng = np.random.default_rng(0)
    front = plain.front.intervals
    X = front[rng.integers(0, len(front), candidates)] * rng.uniform(0.9, 1.1, (candidates, 5))
    problem = hp.TrajectoryProblem(via, paper.limits(), paper.INTERVAL_BOUNDS)
    built = problem.build(np.clip(X, problem.lower, problem.upper))
    robot, links = hp.puma560(), puma560_link_boxes()
    probe = CollisionChecker(robot, [hp.Sphere(radius=0.01, center=np.full(3, 5.0))], links)
    print(
        f"\nBroad phase (the certificate of {candidates} fixed trajectories among spheres of 2 cm "
        "clear of them; ms per trajectory, median of "
        f"{repeats}; swarm mode stops at clearance 0, full mode refines to the resolution)"
    )
    print(
        f"{'obstacles':>10} {'tree swarm':>11} {'all swarm':>10} {'tree full':>10} "
        f"{'all full':>9} {'samples':>8} {'same':>5}"
    )
    first = None
    for count in counts:
        spheres = clear_field(count, probe, built.coeffs, np.random.default_rng(count))
        tree = CollisionChecker(robot, spheres, links)
        old, broadphase.TREE_FROM = broadphase.TREE_FROM, 10**9
        try:
            every = CollisionChecker(robot, spheres, links)
        finally:
            broadphase.TREE_FROM = old
        times, results = [], []
        for stop in (0.0, np.inf):
            for checker in (tree, every):
                run = lambda c=checker, s=stop: c.clearance(built.coeffs, built.intervals, s)  # noqa: E731
                times.append(1e3 * median_time(run, repeats) / candidates)
                results.append(run())
        same = all(
            np.array_equal(results[i].certified > 0, results[i + 1].certified > 0) for i in (0, 2)
        )
        first = times if first is None else first
        print(
            f"{count:>10} {times[0]:>11.3f} {times[1]:>10.3f} {times[2]:>10.3f} {times[3]:>9.3f} "
            f"{np.median(results[2].samples):>8.0f} {same!s:>5}"
        )
    assert first is not None
    print(
        f"  {counts[-1]} against {counts[0]} obstacles: tree {times[0] / first[0]:.1f}x (swarm) "
        f"and {times[2] / first[2]:.1f}x (full) the time per trajectory; every pair "
        f"{times[1] / first[1]:.1f}x and {times[3] / first[3]:.1f}x"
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
        broad, candidates = (1, 100), 5
    else:
        swarm, counts, obstacle_counts, repeats = (
            hp.SwarmConfig(),
            (4, 8, 16, 32),
            (1, 3, 10, 30),
            5,
        )
        broad, candidates = (1, 10, 30, 100, 300, 1000), 100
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
    broad_phase(broad, candidates, repeats)


if __name__ == "__main__":
    main()
