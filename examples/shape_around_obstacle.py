"""A path around an obstacle on the way: shape freedom where retiming finds nothing fast.

The paper benchmark's via-points with one obstacle on the path
(:func:`hybridplan.paper.blocked_scene`; ``sphere`` by default: 4 cm where the wrist passes at
80 % of the fastest obstacle-free trajectory). Timing the paper's family clears it only by slow
detours (``near-via`` and ``mid-segment``: not at all); with
``PlannerConfig(shape=ShapeConfig())`` the jerk-step family bends the path around it. The
script prints both families' outcomes and the clearance certified over the whole motion, checks
the selected member against exact distances at dense samples, and writes

- ``around_<scene>_3d.png``: the arm, the end-effector paths of the selected member and of the
  paper family's fastest least violating one, the obstacle;
- ``around_<scene>_clearance.png``: the distance to the obstacle over time for both;
- ``around_<scene>_front.png``: the front of both families.

    python examples/shape_around_obstacle.py --out around_figures [--scene near-via]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import hybridplan as hp
from hybridplan import paper, plotting


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("around_figures"))
    parser.add_argument("--scene", choices=("sphere", "near-via", "mid-segment"), default="sphere")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    via, obstacles = paper.blocked_scene(args.scene)
    config = hp.PlannerConfig(
        seed=args.seed, interval_bounds=paper.INTERVAL_BOUNDS, shape=hp.ShapeConfig()
    )
    result = hp.plan(via, obstacles, limits=paper.limits(), config=config)
    shape = result.shape
    assert shape is not None
    paper_feasible = int(np.sum(result.front.violation == 0))
    least = int(np.argmin(result.front.violation))
    print(f"blocked path ({args.scene}): {obstacles[0]}")
    print(
        f"paper family alone: {paper_feasible} collision-free members of {len(result.front)}; "
        "its fastest least violating member is certified at "
        f"{1e3 * result.front.clearance[least]:.2f} mm"
    )
    if not result.success:
        print(f"FAILED: {result.message}")
        return 1
    selected = result.trajectory
    checker = result.problem.collision
    assert checker is not None
    t = np.linspace(0.0, selected.duration, 20_001)
    dense = float(checker.distances(selected(t)).distance.min())
    print(
        f"with shape freedom: {int(np.sum(shape.violation == 0))} members, minimum time "
        f"{shape.min_time:.4f} s; selected T = {selected.duration:.3f} s "
        f"({shape.family[shape.selected].value} family), certified clearance "
        f"{1e3 * result.clearance:.2f} mm (exact distances at 20,001 samples: smallest "
        f"{1e3 * dense:.2f} mm); run {result.timings['total']:.1f} s"
    )
    robot = result.inputs.robot
    paths = [(selected, "shape freedom (selected)"), (result.member(least), "paper family")]
    figures = {
        f"around_{args.scene}_3d.png": lambda: plotting.plot_path_3d(
            robot, robot.links, paths, obstacles, instants=5
        ),
        f"around_{args.scene}_clearance.png": lambda: plotting.plot_clearance(
            checker,
            paths,
            certified=[result.clearance, float(result.front.clearance[least])],
        ),
        f"around_{args.scene}_front.png": lambda: plotting.plot_shape_front(result),
    }
    for name, make in figures.items():
        plotting.save_figure(make(), args.out / name)
        print(f"wrote {args.out / name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
