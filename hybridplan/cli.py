"""The ``hybridplan`` command: plan a scenario file, or the paper benchmark.

    hybridplan plan SCENE.toml --out DIR [--seed N] [--no-refine] [--rate HZ] [--quiet]
    hybridplan demo --out DIR [--seed N] [--no-refine] [--rate HZ] [--quiet]

Writes ``result.json`` (the front, the selection, metrics, timings, solver statuses, versions),
``trajectory.csv`` (t and q, qd, qdd, qddd per joint at the rate, in the scenario's angle units;
radians for an arm with a prismatic joint)
and PNG plots (the front, the joints with their limits, the clearance with obstacles). Exit
code 0 on success, 1 when no feasible trajectory exists, 2 for an invalid scenario or option,
each failure with a one-line reason on stderr.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from tqdm import tqdm

from . import export, paper, plotting
from .collision import CollisionChecker
from .config import PlannerConfig
from .errors import HybridplanError, InvalidInput, NotSupportedYet
from .planner import plan
from .refine import Refinement
from .result import PlanResult
from .robot import puma560
from .scenario import Scenario, load_scenario


def _rate(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive, finite rate in Hz, got {text!r}")
    return value


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hybridplan", description="Time-jerk optimal trajectories through via-points."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("plan", help="plan the scenario of a TOML file")
    run.add_argument("scene", type=Path, help="scenario file (TOML; see docs/scenarios.md)")
    demo = commands.add_parser("demo", help="plan the paper benchmark on its defaults")
    for sub in (run, demo):
        sub.add_argument("--out", required=True, type=Path, help="directory for the outputs")
        sub.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
        sub.add_argument(
            "--no-refine", action="store_true", help="the swarm alone (no Ipopt refinement)"
        )
        sub.add_argument(
            "--rate", type=_rate, default=1000.0, help="trajectory.csv sample rate (Hz, 1000)"
        )
        sub.add_argument("--quiet", action="store_true", help="no progress and no summary")
    return parser


def demo_scenario() -> Scenario:
    """The paper benchmark (section 5.1) as a scenario: PUMA560, four via-points, Table IV."""
    robot = puma560()
    config = PlannerConfig(interval_bounds=paper.INTERVAL_BOUNDS, refine="all")
    return Scenario(
        name="paper benchmark (Zhang & Shi 2021, section 5.1)",
        robot=robot,
        via=paper.via(),
        limits=paper.limits(),
        obstacles=(),
        links=None,
        config=config,
        units="deg",
        joint_names=robot.joint_names,
        source=None,
    )


class _Progress:
    """Progress bars over the swarm's iterations and the refinement's solves (tqdm, on stderr;
    off with ``--quiet`` and, by tqdm's rule, when stderr is not a terminal)."""

    def __init__(self, config: PlannerConfig, quiet: bool) -> None:
        self._disable = True if quiet else None
        self._swarm = tqdm(
            total=config.swarm.iterations + 1, desc="swarm", unit="it", disable=self._disable
        )
        refine = config.refinement
        # How many members the swarm leaves is known only once it ends: count without a total.
        self._expected = 1 if refine is not None and refine.members == "selected" else None
        self._refine: tqdm | None = None

    def swarm(self, info: object) -> None:
        self._swarm.update(1)

    def refined(self, record: Refinement) -> None:
        if self._refine is None:
            self._swarm.close()
            self._refine = tqdm(
                total=self._expected, desc="refine", unit="solve", disable=self._disable
            )
        self._refine.update(1)

    def close(self) -> None:
        self._swarm.close()
        if self._refine is not None:
            self._refine.close()


def _figures(scenario: Scenario, result: PlanResult, out: Path, deg: bool) -> list[Path]:
    items: list[tuple[str, Callable[[], object]]] = [
        (
            "front.png",
            (lambda: plotting.plot_refinement(result))
            if result.swarm_front is not None
            else (lambda: plotting.plot_front(result.front, result.selected, deg=deg)),
        ),
        (
            "joints.png",
            lambda: plotting.plot_joint_kinematics(result.trajectory, scenario.limits, deg=deg),
        ),
    ]
    if scenario.obstacles:
        checker = CollisionChecker(
            scenario.robot,
            scenario.obstacles,
            scenario.links,
            scenario.config.collision_resolution,
            scenario.config.self_collision,
        )
        items.append(
            (
                "clearance.png",
                lambda: plotting.plot_clearance(
                    checker,
                    [(result.trajectory, "selected")],
                    scenario.config.margin,
                    certified=result.clearance,
                ),
            )
        )
    written = []
    for name, make in items:
        plotting.save_figure(make(), out / name)
        written.append(out / name)
    return written


def run(
    scenario: Scenario,
    out: Path,
    seed: int | None = None,
    refine: bool = True,
    rate: float = 1000.0,
    quiet: bool = False,
) -> int:
    """Plan ``scenario``, write the outputs into ``out`` and return the exit code."""
    config = scenario.config
    if seed is not None:
        config = dataclasses.replace(config, seed=seed)
    if not refine:
        config = dataclasses.replace(config, refine="none")
    progress = _Progress(config, quiet)
    try:
        result = plan(
            scenario.via,
            scenario.obstacles,
            limits=scenario.limits,
            robot=scenario.robot,
            config=config,
            links=scenario.links,
            callback=progress.swarm,
            refine_callback=progress.refined,
        )
    finally:
        progress.close()
    out.mkdir(parents=True, exist_ok=True)
    names = scenario.joint_names
    # A prismatic joint's positions are metres in any file: degrees only for all-revolute arms.
    units = "rad" if scenario.robot.prismatic.any() else scenario.units
    written = [
        export.write_result_json(out / "result.json", result, names),
        export.write_csv(out / "trajectory.csv", result.trajectory, rate, units, names),
        *_figures(scenario, result, out, units == "deg"),
    ]
    if not result.success:
        print(f"hybridplan: {scenario.name}: {result.message}", file=sys.stderr)
        return 1
    if not quiet:
        T, S2 = result.front.objectives[result.selected]
        swarm, refinement = result.timings["swarm"], result.timings["refinement"]
        lines = [
            f"{scenario.name}: {result.message}",
            f"selected: T = {T:.4f} s, S2 = {S2:.4g} rad/s^3; front of {len(result.front)}; "
            f"swarm {swarm:.2f} s, refinement {refinement:.2f} s",
            *(f"wrote {path}" for path in written),
        ]
        print("\n".join(lines))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        scenario = demo_scenario() if args.command == "demo" else load_scenario(args.scene)
        return run(scenario, args.out, args.seed, not args.no_refine, args.rate, args.quiet)
    except (InvalidInput, NotSupportedYet, OSError) as error:
        print(f"hybridplan: {error}", file=sys.stderr)
        return 2
    except HybridplanError as error:
        print(f"hybridplan: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
