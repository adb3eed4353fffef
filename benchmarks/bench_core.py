"""Core benchmark: batch evaluation throughput and the full default run on the paper benchmark.

    python benchmarks/bench_core.py            # full: several seeds of the 100 x 50 default run
    python benchmarks/bench_core.py --quick    # smoke version for CI

Prints medians of repeated measurements taken side by side in one process. Not a test.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
from scipy.optimize import minimize

import hybridplan as hp
from hybridplan import paper
from hybridplan.optimize import cmopso
from hybridplan.trajectory.spline import NumpyBatch, build, build_batch
from hybridplan.trajectory.symbolic import evaluate_symbolic

VIA = paper.via()
LIMITS = paper.limits()


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def throughput(problem: hp.TrajectoryProblem, repeats: int) -> None:
    rng = np.random.default_rng(0)
    print("\nBatch evaluation (candidates per second, median of", repeats, "repeats)")
    columns = ("evaluate", "spline", "spline numpy", "spline casadi", "all extrema")
    print(f"{'batch':>7} " + " ".join(f"{c:>14}" for c in columns))
    zeros = np.zeros((2, 3, problem.dof))
    for m in (100, 1000):
        X = problem.lower + rng.random((m, problem.n_var)) * (problem.upper - problem.lower)
        t_eval = median_time(lambda X=X: problem.evaluate(X), repeats)
        t_sp = median_time(lambda X=X: build_batch(X, VIA, zeros, "free"), repeats)
        t_np = median_time(lambda X=X: build(NumpyBatch(len(X)), X, VIA, zeros, "free"), repeats)
        t_ca = median_time(lambda X=X: evaluate_symbolic(X, VIA, zeros, "free"), repeats)
        t_ex = median_time(lambda X=X: problem.extrema(X), repeats)
        times = (t_eval, t_sp, t_np, t_ca, t_ex)
        print(f"{m:>7} " + " ".join(f"{m / t:>14,.0f}" for t in times))
    # The swarm's own batches: time spent inside evaluate during one default run.
    spent = []

    def timed(X, rivals=None):
        start = time.perf_counter()
        out = problem.evaluate(X, rivals)
        spent.append(time.perf_counter() - start)
        return out

    config = hp.SwarmConfig()
    archive = cmopso.run(
        timed,
        problem.lower,
        problem.upper,
        config,
        np.random.default_rng(0),
        problem.reference_point,
        offer=problem.time_scaled_copies,
    )
    print(
        f"  inside a default run (batches of {config.size}): {archive.evaluations:,} evaluations "
        f"in {sum(spent):.3f} s = {archive.evaluations / sum(spent):,.0f} per second"
    )
    print("  evaluate = spline + exact limit violation (the swarm's call); spline = the compiled")
    print("  batch (build_batch); spline numpy/casadi = the same construction's one definition")
    print("  through numpy and casadi Function.map; all extrema = spline + exact extrema of every")
    print("  joint and derivative (used for the returned front).")


def sampled_min_time(problem: hp.TrajectoryProblem, start: np.ndarray) -> tuple[float, float]:
    """An independent minimum-time estimate: SLSQP with the limits imposed at dense samples
    (60 per span). Returns its duration and that of the same shape uniformly slowed down until
    the exact check passes (an exactly feasible upper bound on the minimum time)."""
    limits = [problem.limits.velocity, problem.limits.acceleration, problem.limits.jerk]

    def constraints(h):
        spline = hp.ViaPointSpline(VIA, h)
        x = np.linspace(0.0, 1.0, 60)
        t = (spline.times[:-1, None] + spline.intervals[:, None] * x).ravel()
        t = np.clip(t, 0.0, spline.duration)
        parts = [np.pi - np.abs(spline(t, 0)).ravel()]
        for nu, lim in enumerate(limits, start=1):
            parts.append((1.0 - np.abs(spline(t, nu)) / lim).ravel())
        return np.concatenate(parts)

    res = minimize(
        lambda h: h.sum(),
        start,
        jac=lambda h: np.ones_like(h),
        bounds=list(zip(problem.lower, problem.upper)),
        constraints=[{"type": "ineq", "fun": constraints}],
        method="SLSQP",
        options={"maxiter": 300, "ftol": 1e-12},
    )
    h = res.x
    scale = float(problem.evaluate(h[None]).time_scale[0])
    return float(h.sum()), float(h.sum()) * max(scale, 1.0)


def full_runs(problem: hp.TrajectoryProblem, seeds: list[int], swarm: hp.SwarmConfig) -> None:
    print(
        f"\nFull CMOPSO run on the paper benchmark (swarm {swarm.size}, repository "
        f"{swarm.repository}, {swarm.iterations} iterations, time_scaling={swarm.time_scaling}, "
        f"fast_leaders={swarm.fast_leaders}, trim={swarm.trim}, "
        f"no refinement), seeds {seeds}"
    )
    header = f"{'seed':>4} {'wall s':>7} {'members':>7} {'min T s':>8} {'max T s':>8} "
    header += f"{'HV norm':>8} {'SP':>8} {'SP norm':>8} {'Delta':>7} {'Delta n':>8} {'feasible':>8}"
    print(header)
    rows = []
    for seed in seeds:
        config = hp.PlannerConfig(swarm=swarm, seed=seed)
        start = time.perf_counter()
        r = hp.plan(VIA, limits=LIMITS, config=config)
        wall = time.perf_counter() - start
        m = r.metrics
        feas = float(np.mean(r.front.violation == 0))
        sp_deg = hp_sp_deg(r)
        rows.append(
            (
                wall,
                len(r.front),
                m.min_time,
                m.max_time,
                m.hypervolume_normalized,
                sp_deg,
                m.sp_normalized,
                m.delta,
                m.delta_normalized,
                feas,
            )
        )
        print(
            f"{seed:>4} {wall:>7.3f} {len(r.front):>7} {m.min_time:>8.4f} {m.max_time:>8.3f} "
            f"{m.hypervolume_normalized:>8.4f} {sp_deg:>8.4f} {m.sp_normalized:>8.4f} "
            f"{m.delta:>7.4f} {m.delta_normalized:>8.4f} {feas:>8.2f}"
        )
    med = [statistics.median(c) for c in zip(*rows)]
    print(
        f"{'med':>4} {med[0]:>7.3f} {med[1]:>7.0f} {med[2]:>8.4f} {med[3]:>8.3f} {med[4]:>8.4f} "
        f"{med[5]:>8.4f} {med[6]:>8.4f} {med[7]:>7.4f} {med[8]:>8.4f} {med[9]:>8.2f}"
    )
    print("  SP in raw units with jerk in deg/s^3 (as the paper); Delta without a reference front.")
    print("  Paper: 43.286 s run time, T 8.722-15.072 s, SP 1.0854, Delta 0.8927.")
    return rows
    return rows


def min_time_reference(problem: hp.TrajectoryProblem, swarm_min: float, start: np.ndarray) -> None:
    t_sampled, t_exact = sampled_min_time(problem, start)
    print(
        f"\nMinimum time of the spline family: SLSQP with the limits at 60 samples per span "
        f"{t_sampled:.4f} s; the same shape slowed to pass the exact check {t_exact:.4f} s "
        f"(an exactly feasible bound). Swarm median {swarm_min:.4f} s, "
        f"{100 * (swarm_min - t_exact) / t_exact:+.2f} % from it."
    )


def hp_sp_deg(r: hp.PlanResult) -> float:
    """SP with the jerk objective in deg/s^3, the paper's units."""
    from hybridplan.optimize.pareto import spacing

    F = r.front.objectives[r.front.violation == 0].copy()
    F[:, 1] = np.rad2deg(F[:, 1])
    return spacing(F)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny settings (CI smoke run)")
    args = parser.parse_args(argv)
    print(
        f"hybridplan {hp.__version__}, numpy {np.__version__}, Python {platform.python_version()}"
    )
    print(f"machine: {platform.machine()}, {platform.processor() or 'unknown cpu'}")
    problem = hp.TrajectoryProblem(VIA, LIMITS)
    if args.quick:
        throughput(problem, repeats=3)
        full_runs(problem, [0], hp.SwarmConfig(size=20, repository=20, iterations=5))
        print("\n(quick mode: no minimum-time reference)")
    else:
        # Warm up (imports, caches) before timing.
        hp.plan(VIA, limits=LIMITS, config=hp.PlannerConfig(swarm=hp.SwarmConfig(iterations=2)))
        throughput(problem, repeats=21)
        seeds = [0, 1, 2, 3, 4]
        plain = full_runs(problem, seeds, hp.SwarmConfig.plain())
        print("  ^ the paper's plain CMOPSO (time_scaling=False, fast_leaders=0, trim='grid')")
        rows = full_runs(problem, seeds, hp.SwarmConfig())
        print(
            "  ^ default: CMOPSO with time-scaled copies offered to the repository, fast "
            "leaders, trimmed by hypervolume contribution"
        )
        best = hp.plan(VIA, limits=LIMITS, config=hp.PlannerConfig(seed=0))
        min_time_reference(problem, statistics.median(r[2] for r in rows), best.front.intervals[0])
        print(
            f"Plain CMOPSO median minimum time {statistics.median(r[2] for r in plain):.4f} s, "
            f"hypervolume {statistics.median(r[4] for r in plain):.4f} (normalised)."
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
