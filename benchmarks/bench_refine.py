"""Refinement benchmark: swarm alone against the hybrid, and both against a reference front.

    python benchmarks/bench_refine.py            # full: 5 seeds, reference front of 100 points
    python benchmarks/bench_refine.py --quick    # smoke version for CI

On the obstacle-free paper benchmark: the swarm alone (``refine="none"``) and the hybrid
(``refine="all"``: every archive member refined, plus the fastest and smoothest anchors), seed
by seed in one process, against the deterministic epsilon-constraint reference front of
:func:`hybridplan.reference_front`. Targets (issue 4): refining every member takes 5 s or less,
the refined front's hypervolume is at least 0.999 of the reference's, and its minimum time is
within 0.01 % of the reference's. The full run also refines the selected member and the whole
front of obstacle scene (c), against a multistart reference for its minimum time (minimum-time
solves from the six fastest members of the swarm fronts of seeds 0-4; target, issue 14: the
refined front's minimum time within 0.1 % of it). Both runs time the refinement's distance
constraints on scene (c): a working set of link-obstacle pairs evaluated one pair at a time
against the batch the refinement uses (one kinematics call for all its configurations). Prints
medians; not a test.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections import Counter

import numpy as np

import hybridplan as hp
from hybridplan import paper
from hybridplan.collision.gradients import pair_distance_gradient, pair_distance_gradients
from hybridplan.optimize.pareto import hypervolume_2d
from hybridplan.paper.reproduce import rejection_reason
from hybridplan.robot import puma560_link_boxes


def _config(refine: str, seed: int, swarm: hp.SwarmConfig) -> hp.PlannerConfig:
    return hp.PlannerConfig(
        swarm=swarm, seed=seed, interval_bounds=paper.INTERVAL_BOUNDS, refine=refine
    )


def obstacle_free(seeds: list[int], points: int, swarm: hp.SwarmConfig) -> None:
    via, limits = paper.via(), paper.limits()
    problem = hp.TrajectoryProblem(via, limits, paper.INTERVAL_BOUNDS)
    ref = hp.reference_front(problem, points=points)
    ref_hv = hypervolume_2d(ref.objectives, problem.reference_point)
    ref_tmin = float(ref.objectives[0, 0])
    print(
        f"\nReference front: {len(ref)} points in {ref.seconds:.2f} s, minimum time "
        f"{ref_tmin:.6f} s, hypervolume {ref_hv:.4f} s*rad/s^3"
    )
    rows = {"none": [], "all": []}
    records = []
    for seed in seeds:
        for refine in ("none", "all"):
            start = time.perf_counter()
            result = hp.plan(via, limits=limits, config=_config(refine, seed, swarm))
            wall = time.perf_counter() - start
            rows[refine].append(
                (
                    result.metrics.min_time,
                    result.metrics.hypervolume,
                    wall,
                    result.timings["swarm"],
                    result.timings["refinement"],
                )
            )
            if refine == "all":
                records.extend(result.refinements)
    median = {k: np.median(np.array(v), axis=0) for k, v in rows.items()}
    print(f"\nSwarm alone vs hybrid, medians over seeds {seeds}")
    print(f"{'':>22} {'swarm':>12} {'hybrid':>12}")
    labels = ("minimum time (s)", "hypervolume", "wall time (s)", "swarm time (s)")
    for i, label in enumerate(labels):
        print(f"{label:>22} {median['none'][i]:>12.6g} {median['all'][i]:>12.6g}")
    print(f"{'refinement time (s)':>22} {'':>12} {median['all'][4]:>12.3f}")
    hybrid = np.array(rows["all"])
    swarm = np.array(rows["none"])
    print("\nAgainst the reference front (worst seed in brackets)")
    print(
        f"  hypervolume ratio: swarm {np.median(swarm[:, 1]) / ref_hv:.5f} "
        f"[{swarm[:, 1].min() / ref_hv:.5f}], hybrid {np.median(hybrid[:, 1]) / ref_hv:.5f} "
        f"[{hybrid[:, 1].min() / ref_hv:.5f}]   (target >= 0.999)"
    )
    gap = (hybrid[:, 0] - ref_tmin) / ref_tmin * 100
    swarm_gap = (swarm[:, 0] - ref_tmin) / ref_tmin * 100
    print(
        f"  minimum time above the reference's: swarm {np.median(swarm_gap):.4f} %, hybrid "
        f"{np.median(gap):.6f} % [{gap.max():.6f} %]   (target <= 0.01 %)"
    )
    print(
        f"  refinement of every member: median {median['all'][4]:.2f} s, worst "
        f"{hybrid[:, 4].max():.2f} s   (target <= 5 s)"
    )
    members = [r for r in records if r.kind is hp.SolveKind.MEMBER]
    accepted = [r for r in members if r.accepted]
    print(
        f"\nPer member ({len(members)} solves over {len(seeds)} seeds): accepted "
        f"{len(accepted)}, median {1000 * statistics.median(r.seconds for r in members):.1f} ms, "
        f"median {statistics.median(r.iterations for r in members):.0f} Ipopt iterations, "
        f"rounds {dict(sorted(Counter(r.rounds for r in members).items()))}"
    )
    kept = Counter(rejection_reason(r) for r in members if not r.accepted)
    for reason, count in kept.most_common():
        print(f"  kept {count}: {reason}")
    if accepted:
        gain = np.array([(r.before[1] - r.after[1]) / r.before[1] for r in accepted])
        print(
            f"  jerk objective lowered by median {100 * np.median(gain):.2f} % "
            f"(max {100 * gain.max():.2f} %) at unchanged duration"
        )


def multistart_min_time(
    scene: str, seeds: list[int], starts: int, swarm: hp.SwarmConfig
) -> tuple[float, list[float]]:
    """A multistart reference for the minimum time of an obstacle scene: for each seed, the
    swarm's front (no refinement), and from each of its ``starts`` fastest feasible members
    one minimum-time solve (``Refiner.solve(h, "time")``, no bound on
    the jerk). Returns the least exactly feasible duration and every start's result (``nan``:
    infeasible; the least is ``nan`` when none is feasible)."""
    via, obs = paper.obstacle_scene(scene)
    found: list[float] = []
    for seed in seeds:
        result = hp.plan(via, obs, limits=paper.limits(), config=_config("none", seed, swarm))
        front = result.front
        feasible = np.flatnonzero(front.violation == 0)
        order = feasible[np.argsort(front.objectives[feasible, 0])]
        picks = order[:starts]
        refiner = hp.Refiner(result.problem, hp.RefineConfig())
        for i in picks:
            sol = refiner.solve(front.intervals[i], "time")
            ok = sol.evaluation.violation[0] == 0
            found.append(float(sol.evaluation.objectives[0, 0]) if ok else math.nan)
    feasible_found = [t for t in found if math.isfinite(t)]
    return (min(feasible_found) if feasible_found else math.nan), found


def obstacles(scene: str, swarm: hp.SwarmConfig, members: tuple[str, ...]) -> None:
    via, obs = paper.obstacle_scene(scene)
    start = time.perf_counter()
    best, found = multistart_min_time(scene, [0, 1, 2, 3, 4], 6, swarm)
    print(
        f"\nObstacle scene ({scene}): multistart reference minimum time {best:.4f} s "
        f"({np.isfinite(found).sum()} of {len(found)} solves feasible, seeds 0-4, 6 starts "
        f"each, {time.perf_counter() - start:.1f} s)"
    )
    print(f"Obstacle scene ({scene}), seed 0")
    print(
        f"{'refine':>10} {'min time':>10} {'hypervol':>10} {'accepted':>10} "
        f"{'swarm s':>8} {'refine s':>9}"
    )
    for refine in members:
        result = hp.plan(via, obs, limits=paper.limits(), config=_config(refine, 0, swarm))
        n = len(result.refinements)
        ok = sum(r.accepted for r in result.refinements)
        ratio = result.metrics.min_time / best
        print(
            f"{refine:>10} {result.metrics.min_time:>10.4f} {result.metrics.hypervolume:>10.4f} "
            f"{f'{ok}/{n}':>10} {result.timings['swarm']:>8.2f} "
            f"{result.timings['refinement']:>9.2f}   min time / reference {ratio:.5f}"
        )
        kept = Counter(rejection_reason(r) for r in result.refinements if not r.accepted)
        for reason, count in kept.most_common():
            print(f"{'':>12}kept {count}: {reason}")


def distance_batch(sizes: tuple[int, ...], repeats: int) -> None:
    """Distances and gradients of K pairs (a solve's working set has about 10): one call per pair
    against one batch call, on configurations along scene (c)'s via-point path."""
    via, obs = paper.obstacle_scene("c")
    checker = hp.CollisionChecker(hp.puma560(), obs, puma560_link_boxes())
    rng = np.random.default_rng(0)
    all_pairs = [(b, o) for b in range(len(checker.links)) for o in range(len(checker.parts))]
    print("\nDistance constraints, scene (c): K pairs at K configurations")
    print(f"{'K':>5} {'one at a time ms':>17} {'batch ms':>9} {'ratio':>6} {'max |diff|':>11}")
    for k in sizes:
        s = rng.uniform(0, via.shape[0] - 1, k)  # points along the piecewise-linear path
        i = np.minimum(s.astype(int), via.shape[0] - 2)
        Q = via[i] + (s - i)[:, None] * (via[i + 1] - via[i])
        pairs = [all_pairs[j] for j in rng.integers(len(all_pairs), size=k)]
        one, batch = [], []
        for _ in range(repeats):
            start = time.perf_counter()
            single = [pair_distance_gradient(checker, q, *pair) for q, pair in zip(Q, pairs)]
            one.append(time.perf_counter() - start)
            start = time.perf_counter()
            values, gradients = pair_distance_gradients(checker, Q, pairs)
            batch.append(time.perf_counter() - start)
        diff = max(
            max(abs(d - values[j]), np.abs(g - gradients[j]).max())
            for j, (d, g) in enumerate(single)
        )
        a, b = statistics.median(one), statistics.median(batch)
        print(f"{k:>5} {1e3 * a:>17.2f} {1e3 * b:>9.2f} {a / b:>6.2f} {diff:>11.1e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny settings (CI smoke run)")
    args = parser.parse_args()
    if args.quick:
        swarm = hp.SwarmConfig(size=20, iterations=10, repository=20)
        obstacle_free([0], points=6, swarm=swarm)
        distance_batch((10,), repeats=3)
        best, _ = multistart_min_time("a", [0], 1, swarm)
        print(f"\nscene (a), one minimum-time start: {best:.4f} s")
        return
    swarm = hp.SwarmConfig()
    obstacle_free([0, 1, 2, 3, 4], points=100, swarm=swarm)
    distance_batch((1, 10, 30, 100), repeats=21)
    obstacles("c", swarm, ("none", "selected", "all"))


if __name__ == "__main__":
    main()
