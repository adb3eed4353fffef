"""Our CMOPSO (and the hybrid) against pymoo's NSGA-II, CMOPSO and MOPSO-CD at the same budget.

    python benchmarks/compare_moo.py                # full: 5 seeds obstacle-free, 3 scene (c)
    python benchmarks/compare_moo.py --scene free   # obstacle-free only
    python benchmarks/compare_moo.py --quick        # smoke version for CI (tiny settings)

Every algorithm sees the same :class:`hybridplan.TrajectoryProblem` (same evaluator, bounds,
hypervolume reference point) and the same evaluation budget: ``size * (iterations + 1)``
(5,100 for 100 x 50), which is what our swarm spends. pymoo's ``CMOPSO`` is the
competitive-mechanism MOPSO of Zhang et al. 2018, not the paper's algorithm despite the name.
Front metrics are computed by the same code for every row (:mod:`hybridplan.optimize.pareto` on the
feasible members returned). Needs ``pip install ".[bench]"`` (pymoo). Prints medians and
min-max over seeds; not a test.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

import hybridplan as hp
from hybridplan import paper
from hybridplan.collision import CollisionChecker
from hybridplan.optimize.pareto import hypervolume_2d, spacing, spread, unique_rows_mask
from hybridplan.optimize.problem import TrajectoryProblem
from hybridplan.robot import puma560_link_boxes

try:
    from pymoo.algorithms.moo.cmopso import CMOPSO
    from pymoo.algorithms.moo.mopso_cd import MOPSO_CD
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize
except ImportError:  # pragma: no cover - the message is the point
    sys.exit('compare_moo.py needs pymoo: python -m pip install ".[bench]"')


@dataclass
class Run:
    """One algorithm on one seed. ``optimizer`` is the search loop alone (our swarm stage, or
    pymoo's ``minimize``); ``evaluator`` the time spent inside ``TrajectoryProblem.evaluate``
    during it."""

    wall: float
    optimizer: float
    evaluations: int
    evaluator: float
    hypervolume: float
    min_time: float
    sp: float
    delta: float
    feasible_share: float
    returned: int
    duplicates: int
    refine_seconds: float = float("nan")
    solves: float = float("nan")


class Clock:
    """Counts rows and seconds spent in ``TrajectoryProblem.evaluate`` while ``active``."""

    def __init__(self) -> None:
        self.active = True
        self.rows = 0
        self.seconds = 0.0


@contextlib.contextmanager
def timed_evaluate(clock: Clock) -> Iterator[None]:
    # plan() builds its problem internally; wrapping the method for the duration of one call is
    # the only way to time its evaluator without re-implementing plan().
    original = TrajectoryProblem.evaluate

    def evaluate(self, X, rivals=None):
        start = time.perf_counter()
        ev = original(self, X, rivals)
        if clock.active:
            clock.seconds += time.perf_counter() - start
            clock.rows += ev.objectives.shape[0]
        return ev

    TrajectoryProblem.evaluate = evaluate
    try:
        yield
    finally:
        TrajectoryProblem.evaluate = original


def measure(F: np.ndarray, CV: np.ndarray, X: np.ndarray, reference: np.ndarray) -> dict:
    """The front metrics of one returned set, identical for every row."""
    ok = CV <= 0
    Ff = F[ok]
    share = float(ok.mean()) if ok.size else 0.0
    nan = float("nan")
    duplicates = int(X.shape[0] - unique_rows_mask(X).sum()) if X.shape[0] else 0
    if Ff.shape[0] == 0:
        return dict(
            hypervolume=0.0,
            min_time=nan,
            sp=nan,
            delta=nan,
            feasible_share=share,
            returned=int(F.shape[0]),
            duplicates=duplicates,
        )
    return dict(
        hypervolume=hypervolume_2d(Ff, reference),
        min_time=float(Ff[:, 0].min()),
        sp=spacing(Ff, normalize=True),
        delta=spread(Ff, normalize=True).delta,
        feasible_share=share,
        returned=int(F.shape[0]),
        duplicates=duplicates,
    )


def scene_data(scene: str) -> tuple[np.ndarray, tuple]:
    if scene == "free":
        return paper.via(), ()
    return paper.obstacle_scene(scene)


def make_problem(via: np.ndarray, obstacles: tuple) -> TrajectoryProblem:
    """The problem exactly as plan() builds it on its defaults (fresh per run: no shared caches)."""
    cfg = hp.PlannerConfig()
    robot = hp.puma560()
    limits = paper.limits()
    if limits.position is None:
        limits = limits.with_position(robot.position_limits)
    checker = None
    if obstacles:
        checker = CollisionChecker(
            robot,
            obstacles,
            puma560_link_boxes(),
            cfg.collision_resolution,
            cfg.self_collision,
        )
    return TrajectoryProblem(
        via,
        limits,
        paper.INTERVAL_BOUNDS,
        cfg.virtual_points,
        collision=checker,
        margin=cfg.margin,
    )


class Wrapped(Problem):
    """The trajectory problem for pymoo: ``G = violation`` (>= 0, feasible iff 0)."""

    def __init__(self, problem: TrajectoryProblem, clock: Clock) -> None:
        super().__init__(
            n_var=problem.n_var, n_obj=2, n_ieq_constr=1, xl=problem.lower, xu=problem.upper
        )
        self.inner = problem
        self.clock = clock

    def _evaluate(self, x, out, *args, **kwargs):
        start = time.perf_counter()
        ev = self.inner.evaluate(x)
        self.clock.seconds += time.perf_counter() - start
        self.clock.rows += x.shape[0]
        out["F"] = ev.objectives
        out["G"] = ev.violation[:, None]


def run_pymoo(make_algorithm: Callable[[], object], scene: str, seed: int, budget: int) -> Run:
    via, obstacles = scene_data(scene)
    problem = make_problem(via, obstacles)
    clock = Clock()
    wrapped = Wrapped(problem, clock)
    start = time.perf_counter()
    res = minimize(wrapped, make_algorithm(), termination=("n_eval", budget), seed=seed)
    wall = time.perf_counter() - start
    opt = res.opt
    F = np.atleast_2d(opt.get("F"))
    CV = np.atleast_1d(opt.get("CV").ravel())
    X = np.atleast_2d(opt.get("X"))
    return Run(
        wall=wall,
        optimizer=wall,
        evaluations=clock.rows,
        evaluator=clock.seconds,
        **measure(F, CV, X, problem.reference_point),
    )


def run_ours(scene: str, seed: int, swarm: hp.SwarmConfig, refine: str) -> Run:
    via, obstacles = scene_data(scene)
    reference = make_problem(via, obstacles).reference_point
    config = hp.PlannerConfig(
        swarm=swarm, seed=seed, interval_bounds=paper.INTERVAL_BOUNDS, refine=refine
    )
    clock = Clock()

    def stop_counting(info: hp.cmopso.IterationInfo) -> None:
        # After the last iteration plan() re-evaluates the repository (assemble): not the swarm's.
        if info.iteration == info.iterations:
            clock.active = False

    with timed_evaluate(clock):
        start = time.perf_counter()
        result = hp.plan(
            via, obstacles, limits=paper.limits(), config=config, callback=stop_counting
        )
        wall = time.perf_counter() - start
    if clock.rows != result.evaluations:
        raise RuntimeError(
            f"counted {clock.rows} evaluator rows in the swarm but plan() reports "
            f"{result.evaluations} evaluations"
        )
    front = result.front
    solves = [r for r in result.refinements if r.kind is not hp.SolveKind.ANCHOR]
    return Run(
        wall=wall,
        optimizer=result.timings["swarm"],
        evaluations=result.evaluations,
        evaluator=clock.seconds,
        refine_seconds=result.timings["refinement"] if refine != "none" else float("nan"),
        solves=float(len(solves)) if refine != "none" else float("nan"),
        **measure(front.objectives, front.violation, front.intervals, reference),
    )


def variants(
    size: int, iterations: int, repository: int, hybrid: bool
) -> dict[str, Callable[[str, int], Run]]:
    budget = size * (iterations + 1)
    default = hp.SwarmConfig(size=size, iterations=iterations, repository=repository)
    plain = hp.SwarmConfig.plain(size=size, iterations=iterations, repository=repository)
    out = {
        "ours CMOPSO (default)": lambda sc, s: run_ours(sc, s, default, "none"),
        "ours plain (no t-scal)": lambda sc, s: run_ours(sc, s, plain, "none"),
    }
    if hybrid:
        out["ours CMOPSO + refine"] = lambda sc, s: run_ours(sc, s, default, "all")
    out["pymoo NSGA-II"] = lambda sc, s: run_pymoo(lambda: NSGA2(pop_size=size), sc, s, budget)
    out["pymoo CMOPSO"] = lambda sc, s: run_pymoo(lambda: CMOPSO(pop_size=size), sc, s, budget)
    # archive_size = our repository size (pymoo's default is 200) for a like-for-like front.
    out["pymoo MOPSO-CD"] = lambda sc, s: run_pymoo(
        lambda: MOPSO_CD(pop_size=size, archive_size=repository), sc, s, budget
    )
    return out


COLUMNS = (
    # (header, attribute or function, format)
    ("wall s", lambda r: r.wall, "{:.3f}"),
    ("opt s", lambda r: r.optimizer, "{:.3f}"),
    ("evals", lambda r: r.evaluations, "{:.0f}"),
    ("us/eval", lambda r: 1e6 * r.optimizer / r.evaluations, "{:.1f}"),
    ("ovh us/ev", lambda r: 1e6 * (r.optimizer - r.evaluator) / r.evaluations, "{:.1f}"),
    ("eval %", lambda r: 100 * r.evaluator / r.optimizer, "{:.0f}"),
    ("HV", lambda r: r.hypervolume, "{:.3f}"),
    ("min T s", lambda r: r.min_time, "{:.4f}"),
    ("SP", lambda r: r.sp, "{:.4f}"),
    ("Delta", lambda r: r.delta, "{:.3f}"),
    ("feas %", lambda r: 100 * r.feasible_share, "{:.0f}"),
    ("ret", lambda r: r.returned, "{:.0f}"),
    ("dup", lambda r: r.duplicates, "{:.0f}"),
    ("refine s", lambda r: r.refine_seconds, "{:.2f}"),
    ("solves", lambda r: r.solves, "{:.0f}"),
)


def _fmt(fmt: str, value: float) -> str:
    return "—" if not np.isfinite(value) else fmt.format(value)


def table(runs: dict[str, list[Run]], stat: str) -> None:
    """One row per algorithm: the median over seeds, or ``min–max``; columns sized to fit."""
    rows = []
    for rs in runs.values():
        cells = []
        for _, get, fmt in COLUMNS:
            values = np.array([get(r) for r in rs], dtype=float)
            finite = values[np.isfinite(values)]
            if not finite.size:
                cells.append("—")
            elif stat == "median":
                cells.append(_fmt(fmt, float(np.median(finite))))
            else:
                cells.append(f"{_fmt(fmt, finite.min())}–{_fmt(fmt, finite.max())}")
        rows.append(cells)
    names = list(runs)
    first = max(len(k) for k in names)
    widths = [max(len(h), *(len(c[i]) for c in rows)) + 2 for i, (h, _, _) in enumerate(COLUMNS)]
    print(f"{'':<{first}}" + "".join(f"{h:>{w}}" for (h, _, _), w in zip(COLUMNS, widths)))
    for name, cells in zip(names, rows):
        print(f"{name:<{first}}" + "".join(f"{c:>{w}}" for c, w in zip(cells, widths)))


def median(rows: list[Run], get: Callable[[Run], float]) -> float:
    return float(statistics.median(get(r) for r in rows))


def verdicts(runs: dict[str, list[Run]]) -> None:
    hv = {k: median(v, lambda r: r.hypervolume) for k, v in runs.items()}
    pymoo = {k: v for k, v in hv.items() if k.startswith("pymoo")}
    ours_rows = [k for k in ("ours CMOPSO (default)", "ours plain (no t-scal)") if k in hv]
    if not pymoo or not ours_rows:
        print("  (a verdict needs one of our rows and one of pymoo's)")
        return
    best_name = max(pymoo, key=pymoo.get)
    best = pymoo[best_name]

    def verdict(ok: bool) -> str:
        return "MET" if ok else "NOT MET"

    for ours in ours_rows:
        print(
            f"  {ours} HV >= pymoo's best ({best_name}): {hv[ours]:.4f} vs {best:.4f} -> "
            f"{verdict(hv[ours] >= best)}"
        )
    if "ours CMOPSO + refine" in runs:
        hyb = hv["ours CMOPSO + refine"]
        others = {k: v for k, v in hv.items() if k != "ours CMOPSO + refine"}
        second = max(others, key=others.get)
        tmin = {k: median(v, lambda r: r.min_time) for k, v in runs.items()}
        t_others = min(v for k, v in tmin.items() if k != "ours CMOPSO + refine")
        print(
            f"  hybrid beats all in HV: {hyb:.4f} vs best other {others[second]:.4f} "
            f"({second}) -> {verdict(hyb > others[second])}; min time "
            f"{tmin['ours CMOPSO + refine']:.4f} s vs best other {t_others:.4f} s"
        )
    per = {k: median(v, lambda r: r.optimizer / r.evaluations) for k, v in runs.items()}
    ovh = {
        k: median(v, lambda r: (r.optimizer - r.evaluator) / r.evaluations) for k, v in runs.items()
    }
    nsga = "pymoo NSGA-II"
    for ours in ours_rows if nsga in per else ():
        print(
            f"  {ours} wall/eval <= NSGA-II's: {1e6 * per[ours]:.1f} vs {1e6 * per[nsga]:.1f} "
            f"us -> {verdict(per[ours] <= per[nsga])} (algorithm overhead {1e6 * ovh[ours]:.1f} "
            f"vs {1e6 * ovh[nsga]:.1f} us/eval)"
        )


def benchmark(
    scene: str,
    seeds: list[int],
    size: int,
    iterations: int,
    repository: int,
    hybrid: bool,
    only: list[str] | None = None,
) -> None:
    algorithms = variants(size, iterations, repository, hybrid)
    if only:
        algorithms = {k: f for k, f in algorithms.items() if any(o in k for o in only)}
    runs: dict[str, list[Run]] = {k: [] for k in algorithms}
    label = "obstacle-free paper benchmark" if scene == "free" else f"obstacle scene ({scene})"
    print(
        f"\n== {label}: pop {size}, budget {size * (iterations + 1)} evaluations, seeds {seeds}",
        flush=True,
    )
    start = time.perf_counter()
    for seed in seeds:
        for name, fn in algorithms.items():
            runs[name].append(fn(scene, seed))
            r = runs[name][-1]
            print(
                f"  seed {seed} {name:<24} {r.wall:7.2f} s  HV {r.hypervolume:.3f}",
                file=sys.stderr,
                flush=True,
            )
    print(f"(all runs of this scene: {time.perf_counter() - start:.1f} s)")
    print("\nMedians over seeds")
    table(runs, "median")
    print("\nMin–max over seeds")
    table(runs, "range")
    print("\nTargets")
    verdicts(runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny settings (CI smoke run)")
    parser.add_argument("--scene", choices=("free", "c", "both"), default="both")
    parser.add_argument("--seeds", type=int, default=5, help="seeds without obstacles")
    parser.add_argument("--scene-seeds", type=int, default=3, help="seeds on scene (c)")
    parser.add_argument("--no-refine", action="store_true", help="skip the hybrid row")
    parser.add_argument(
        "--only",
        nargs="+",
        metavar="TEXT",
        help="run only the rows whose name contains one of these (e.g. 'default' NSGA-II)",
    )
    args = parser.parse_args()
    print(
        "Columns: wall = whole call (plan() or minimize()); opt = search loop (our swarm stage, "
        "pymoo's minimize); us/eval = opt / evals; ovh = (opt - time inside the evaluator) / "
        "evals; HV, SP (normalised), Delta (normalised), min T on the feasible members returned; "
        "feas = feasible share of the returned set; ret = returned members; dup = duplicate "
        "decision vectors among them; the hybrid's evals are the swarm's, its Ipopt solves "
        "are counted separately (solves)."
    )
    if args.quick:
        benchmark("free", [0], size=10, iterations=2, repository=10, hybrid=not args.no_refine)
        return
    if args.scene in ("free", "both"):
        benchmark("free", list(range(args.seeds)), 100, 50, 100, not args.no_refine, args.only)
    if args.scene in ("c", "both"):
        benchmark("c", list(range(args.scene_seeds)), 100, 50, 100, not args.no_refine, args.only)


if __name__ == "__main__":
    main()
