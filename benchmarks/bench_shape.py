"""Shape-freedom benchmark: our minimum time against the physical limit, computed in the same run.

    python benchmarks/bench_shape.py            # full: 3 seeds per case
    python benchmarks/bench_shape.py --quick    # smoke version for CI (one seed, small swarm)

For each case the physical limit comes first: the fastest jerk-limited motion through the same
via-points within the same limits, by direct transcription
(:func:`hybridplan.jerk_limited_min_time`: a triple integrator per joint, piecewise-constant
jerk, ``--steps`` equal steps per segment, exact integration, Ipopt). Then the default plan with
shape freedom, seed by seed: the minimum time of both families, our time / limit, the wall time,
the hypervolume of the paper front and of the front of both families (same reference point),
and an independent dense check of every returned member (at least 1e5 samples each: via-points,
limits, zero end velocity, acceleration and jerk). Cases:

- the paper benchmark (Table IV), no obstacles (targets: min time <= 7.70 s, run <= 5 s, the
  front of both families dominating the paper front, every member passing the dense check);
- three blocked-path scenes where timing alone finds nothing
  (:func:`hybridplan.paper.blocked_scene`): the issue's sphere, one near a via configuration,
  one in the middle of a segment (targets: a certified collision-free front, run <= 15 s, the
  certificate within 1 mm of the true clearance wherever that is below 1 cm: the true clearance
  measured by exact distances at 5e3 samples and again around the five lowest minima);
- the 16-waypoint path: equal-time samples of the paper family's fastest trajectory (target:
  min time within 5 % of its limit, run <= 10 s).

Prints medians; not a test.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import hybridplan as hp
from hybridplan import paper
from hybridplan.optimize.pareto import hypervolume_2d

# The paper family's fastest trajectory through the paper's via-points (refine="all").
PAPER_FASTEST = np.array([0.58153909, 2.43643355, 2.47914129, 2.31199964, 0.68405178])


def dense_path(count: int) -> np.ndarray:
    """``count`` waypoints at equal times along the paper family's fastest trajectory."""
    spline = hp.ViaPointSpline(paper.via(), PAPER_FASTEST)
    return spline(np.linspace(0.0, spline.duration, count))


def dense_check(member: object, via: np.ndarray, limits: hp.Limits, samples: int) -> float:
    """The worst of: via-point error (rad, at the via times), limit usage minus 1 (relative,
    velocity/acceleration/jerk), end velocity/acceleration/jerk (SI), over ``samples`` times
    spread evenly. A member passes when all three are within 1e-9."""
    t = np.linspace(0.0, member.duration, samples)  # type: ignore[attr-defined]
    worst_via = float(np.abs(member(member.via_times, 0) - via).max())  # type: ignore[operator,attr-defined]
    usage = 0.0
    for nu, limit in enumerate((limits.velocity, limits.acceleration, limits.jerk), start=1):
        usage = max(usage, float((np.abs(member(t, nu)) / limit).max()))  # type: ignore[operator]
    ends = np.array([member(np.array([0.0, member.duration]), nu) for nu in (1, 2, 3)])  # type: ignore[operator,attr-defined]
    return max(worst_via, usage - 1.0, float(np.abs(ends).max()))


def true_clearance(checker: hp.CollisionChecker, member: object, samples: int) -> float:
    """The smallest exact distance along a member: ``samples`` even times, then as many
    again around each of the five lowest local minima."""
    t = np.linspace(0.0, member.duration, samples)  # type: ignore[attr-defined]
    d = checker.distances(member(t, 0)).distance  # type: ignore[operator]
    padded = np.concatenate([[np.inf], d, [np.inf]])
    local = np.flatnonzero((d <= padded[:-2]) & (d <= padded[2:]))
    step = t[1] - t[0]
    near = np.concatenate(
        [np.linspace(t[i] - step, t[i] + step, 401) for i in local[np.argsort(d[local])[:5]]]
    )
    near = np.clip(near, 0.0, member.duration)  # type: ignore[attr-defined]
    return float(min(d.min(), checker.distances(member(near, 0)).distance.min()))  # type: ignore[operator]


def run_case(
    name: str,
    via: np.ndarray,
    obstacles: tuple,
    seeds: list[int],
    swarm: hp.SwarmConfig,
    steps: int,
    samples: int,
) -> None:
    limits = paper.limits()
    start = time.perf_counter()
    limit = hp.jerk_limited_min_time(via, limits, steps=steps)
    print(
        f"\n== {name}: {via.shape[0]} via-points, {len(obstacles)} obstacle(s)\n"
        f"physical limit (direct transcription, {steps} steps per segment): "
        f"{limit.duration:.4f} s in {time.perf_counter() - start:.1f} s"
        + ("" if not obstacles else " (obstacle-free: a lower bound here)")
    )
    rows = []
    for seed in seeds:
        config = hp.PlannerConfig(
            swarm=swarm, seed=seed, interval_bounds=paper.INTERVAL_BOUNDS, shape=hp.ShapeConfig()
        )
        start = time.perf_counter()
        result = hp.plan(via, obstacles, limits=limits, config=config)
        wall = time.perf_counter() - start
        shape = result.shape
        assert shape is not None
        ok = shape.violation == 0
        worst = max(dense_check(m, via, limits, samples) for m in shape.members)
        paper_ok = result.front.violation == 0
        paper_hv = (
            hypervolume_2d(result.front.objectives[paper_ok], result.problem.reference_point)
            if paper_ok.any()
            else 0.0
        )
        gap = float("nan")
        if obstacles:
            checker = result.problem.collision
            assert checker is not None
            gaps = []
            for member, certified in zip(shape.members, shape.clearance):
                true = true_clearance(checker, member, 5_000)
                if true < 0.01:
                    gaps.append(true - certified)
            gap = max(gaps) if gaps else 0.0
        rows.append(
            (
                seed,
                shape.min_time,
                shape.paper_min_time,
                shape.min_time / limit.duration,
                wall,
                shape.hypervolume,
                paper_hv,
                int(ok.sum()),
                len(shape),
                worst,
                float(shape.clearance[ok].min()) if ok.any() else float("nan"),
                gap,
                result.status.value,
            )
        )
    print(
        "seed  min T [s]  paper T [s]  T/limit   run [s]  HV both   HV paper  feasible  "
        "dense worst  min clear [mm]  cert gap [mm]  status"
    )
    for r in rows:
        print(
            f"{r[0]:>4}  {r[1]:9.4f}  {r[2]:11.4f}  {r[3]:7.4f}  {r[4]:8.2f}  {r[5]:8.3f}  "
            f"{r[6]:8.3f}  {r[7]:>4}/{r[8]:<4}  {r[9]:11.2e}  {r[10] * 1e3:14.3f}  "
            f"{r[11] * 1e3:13.3f}  {r[12]}"
        )
    print(
        f"median: min time {statistics.median(r[1] for r in rows):.4f} s, "
        f"ratio {statistics.median(r[3] for r in rows):.4f}, "
        f"run {statistics.median(r[4] for r in rows):.2f} s"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one seed, small swarm (CI smoke)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=100, help="transcription steps per segment")
    args = parser.parse_args()
    seeds = [0] if args.quick else args.seeds
    swarm = hp.SwarmConfig(size=30, iterations=10) if args.quick else hp.SwarmConfig()
    steps = 20 if args.quick else args.steps
    samples = 10_001 if args.quick else 100_001
    cases = [("paper benchmark", paper.via(), ())]
    names = ["sphere"] if args.quick else ["sphere", "near-via", "mid-segment"]
    for name in names:
        via, obstacles = paper.blocked_scene(name)
        cases.append((f"blocked path ({name})", via, obstacles))
    if not args.quick:
        cases.append(("16-waypoint path", dense_path(16), ()))
    for name, via, obstacles in cases:
        run_case(name, via, obstacles, seeds, swarm, steps, samples)


if __name__ == "__main__":
    main()
