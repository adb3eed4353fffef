"""Per-stage profile of one default run: where the wall time goes, so the next optimisation has a
target.

    python benchmarks/profile_stages.py            # paper benchmark (refine all) and scene (c)
    python benchmarks/profile_stages.py --quick    # smoke version for CI

Wraps the stage functions the planner calls (spline construction, exact limit check, certified
clearance, time-scaled copies, archive/grid, the refinement's parts, the final selection) with
timers and prints, per planner phase, the seconds and share of each. Not a test.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Callable
from contextlib import contextmanager

import hybridplan as hp
from hybridplan import paper, planner
from hybridplan.collision import CollisionChecker
from hybridplan.optimize import cmopso, front, problem
from hybridplan.optimize.refine import exchange, nlp


class Profile:
    """Seconds per (phase, stage); nested stages are charged to the innermost one only."""

    def __init__(self) -> None:
        self.seconds: dict[tuple[str, str], float] = defaultdict(float)
        self.calls: dict[tuple[str, str], int] = defaultdict(int)
        self.phase = "setup"
        self._stack: list[list[float]] = []

    def timed(self, stage: str, fn: Callable) -> Callable:
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            self._stack.append([0.0])
            try:
                return fn(*args, **kwargs)
            finally:
                inner = self._stack.pop()[0]
                spent = time.perf_counter() - start
                self.seconds[(self.phase, stage)] += spent - inner
                self.calls[(self.phase, stage)] += 1
                if self._stack:
                    self._stack[-1][0] += spent

        return wrapper

    def phased(self, phase: str, fn: Callable) -> Callable:
        def wrapper(*args, **kwargs):
            previous, self.phase = self.phase, phase
            try:
                return self.timed("(the rest of the phase)", fn)(*args, **kwargs)
            finally:
                self.phase = previous

        return wrapper


@contextmanager
def instrumented(profile: Profile):
    """Patch the stage functions where the planner looks them up; restore them afterwards."""
    patches = [
        (problem, "build_batch", "spline construction"),
        (problem, "limit_check", "exact limit check"),
        (CollisionChecker, "clearance", "certified clearance"),
        (problem.TrajectoryProblem, "time_scaled_copies", "time-scaled copies"),
        (cmopso, "archive_update", "archive update (dominance, trim)"),
        (cmopso, "grid_cells", "grid and leaders"),
        (cmopso, "select_leaders", "grid and leaders"),
        (cmopso, "hypervolume_2d", "history hypervolume"),
        (exchange.ExchangeLoop, "_limit_set", "refine: critical points"),
        (exchange.ExchangeLoop, "_distance_set", "refine: distance working set"),
        (nlp.EpsilonNLP, "build", "refine: NLP build"),
        (nlp.RoundSolver, "__call__", "refine: Ipopt solve"),
        (front, "select", "selection and metrics"),
    ]
    phases = [
        (planner.cmopso, "run", "swarm"),
        (planner, "refine_front", "refinement"),
        (planner, "assemble", "final front"),
    ]
    saved = []
    for owner, name, stage in patches:
        saved.append((owner, name, getattr(owner, name)))
        setattr(owner, name, profile.timed(stage, getattr(owner, name)))
    for owner, name, phase in phases:
        saved.append((owner, name, getattr(owner, name)))
        setattr(owner, name, profile.phased(phase, getattr(owner, name)))
    try:
        yield
    finally:
        for owner, name, original in reversed(saved):
            setattr(owner, name, original)


def report(title: str, run: Callable[[], hp.PlanResult]) -> None:
    profile = Profile()
    with instrumented(profile):
        start = time.perf_counter()
        result = run()
        total = time.perf_counter() - start
    print(f"\n{title}: {total:.3f} s wall, {result.evaluations} evaluations, {result.message}")
    print(f"  {'phase':<12} {'stage':<34} {'calls':>7} {'seconds':>9} {'share':>7}")
    accounted = 0.0
    order = {"setup": 0, "swarm": 1, "refinement": 2, "final front": 3}
    for (phase, stage), seconds in sorted(
        profile.seconds.items(), key=lambda kv: (order[kv[0][0]], -kv[1])
    ):
        accounted += seconds
        calls = profile.calls[(phase, stage)]
        print(f"  {phase:<12} {stage:<34} {calls:>7} {seconds:>9.3f} {seconds / total:>6.1%}")
    print(f"  {'':<12} {'outside the phases (setup)':<34} {'':>7} {total - accounted:>9.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny settings (CI smoke run)")
    args = parser.parse_args()
    swarm = hp.SwarmConfig(size=10, iterations=3, repository=10) if args.quick else hp.SwarmConfig()
    free = hp.PlannerConfig(swarm=swarm, interval_bounds=paper.INTERVAL_BOUNDS, refine="all")
    report(
        "Paper benchmark, refine='all'",
        lambda: hp.plan(paper.via(), limits=paper.limits(), config=free),
    )
    if args.quick:
        return
    via, obstacles = paper.obstacle_scene("c")
    guarded = hp.PlannerConfig(
        swarm=swarm, interval_bounds=paper.INTERVAL_BOUNDS, refine="selected"
    )
    report(
        "Obstacle scene (c), refine='selected'",
        lambda: hp.plan(via, obstacles, limits=paper.limits(), config=guarded),
    )


if __name__ == "__main__":
    main()
