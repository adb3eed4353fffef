"""Real arms: plain link boxes against boxes with rounded edges, side by side in one run.

1. **Tightness.** For each arm of the catalogue: random configurations within its limits and,
   for each, a sphere obstacle (radius 3 cm) near a random link box (halfway between its
   centre and a corner, pushed out by 3-11 cm in a random direction). The URDF's own collision
   meshes give the true distance (coal); where it is positive, each geometry's distance (the
   checker's) is never larger. Printed: the distance each geometry loses to the meshes (median
   and 95th percentile, where the true distance is between 0 and 10 cm), how often the
   rounded edges win more than 5 mm there, and the time of one batch of distance queries (all
   configurations against 10 of the spheres, median of 3).
2. **Scenes.** The default run of the shipped real-arm scenes with each geometry, per seed:
   run time, minimum time, hypervolume, and the fastest member's certified clearance.

    python benchmarks/bench_arms.py [--configs 300] [--seeds 0 1 2] [--arms panda xarm7]
                                    [--scenes panda_table xarm7_table kinova_table]
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

import hybridplan as hp
from hybridplan.collision import CollisionChecker
from hybridplan.robot import ARMS, example_robot
from hybridplan.robot.catalogue import arm_files, example_robot_data

GEOMETRIES = ("boxes", "rounded")
SCENES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"


def mesh_distances(robot: hp.Robot, Q: np.ndarray, spheres: np.ndarray, radius: float):
    """True distances ``(k,)`` from the URDF's collision meshes to one sphere per
    configuration, and the world vertices of every moving element per configuration."""
    urdf, _ = arm_files(robot.name)
    elements = pin.buildGeomFromUrdf(
        robot.model, str(urdf), pin.GeometryType.COLLISION, package_dirs=[str(example_robot_data())]
    )
    data, gdata = robot.model.createData(), elements.createData()
    moving = [i for i, g in enumerate(elements.geometryObjects) if g.parentJoint > 0]
    ball, request = coal.Sphere(radius), coal.DistanceRequest()
    out = np.empty(len(Q))
    for k, (q, centre) in enumerate(zip(Q, spheres, strict=True)):
        pin.updateGeometryPlacements(
            robot.model, data, elements, gdata, robot.pinocchio_configuration(q)
        )
        where = coal.Transform3s(np.eye(3), centre)
        best = np.inf
        for i in moving:
            pose = coal.Transform3s(gdata.oMg[i].rotation, gdata.oMg[i].translation)
            result = coal.DistanceResult()
            shape = elements.geometryObjects[i].geometry
            best = min(best, coal.distance(shape, pose, ball, where, request, result))
        out[k] = best
    return out


def near_spheres(robot: hp.Robot, Q: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One sphere centre per configuration: the midpoint of a random link box's centre and one
    of its corners, pushed out in a random direction by the sphere's radius and 0-8 cm."""
    poses = robot.forward_kinematics_batch(Q)
    out = np.empty((len(Q), 3))
    for k in range(len(Q)):
        box = robot.links[rng.integers(len(robot.links))]
        corners = box.corners(poses[k, box.joint])
        start = corners[rng.integers(8)] * 0.5 + corners.mean(axis=0) * 0.5
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        out[k] = start + direction * (0.03 + rng.uniform(0.0, 0.08))
    return out


def tightness(names: list[str], count: int) -> None:
    print("## Tightness: distance lost to the URDF's meshes (sphere of 3 cm near the arm)")
    print()
    print(
        "| arm | geometry | shapes | rounded | lost, median (mm) | lost, 95 % (mm) "
        "| rounded wins > 5 mm | batch time (ms) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name in names:
        rng = np.random.default_rng(0)
        kinematic = example_robot(name, collision=False)
        low, high = np.clip(kinematic.position_limits, -np.pi, np.pi).T
        Q = rng.uniform(low, high, (count, kinematic.dof))
        robots = {g: example_robot(name, geometry=g) for g in GEOMETRIES}
        spheres = near_spheres(robots["boxes"], Q, rng)
        truth = mesh_distances(robots["boxes"], Q, spheres, 0.03)
        near = (truth > 0.0) & (truth < 0.1)
        values = {}
        for geometry, robot in robots.items():
            got = np.array(
                [
                    CollisionChecker(robot, [hp.Sphere(0.03, c)]).distances(q[None]).distance[0]
                    for q, c in zip(Q, spheres, strict=True)
                ]
            )
            # The time of one batch: every configuration against 10 of the spheres at once.
            checker = CollisionChecker(robot, [hp.Sphere(0.03, c) for c in spheres[:10]])
            seconds = []
            for _ in range(3):
                start = time.perf_counter()
                checker.distances(Q)
                seconds.append(time.perf_counter() - start)
            # Where the sphere is clear of the meshes (coal's depth into a mesh is its distance
            # to the nearest triangle, not a depth), no shape may be farther than the meshes.
            clear = truth > 0.0
            assert np.all(got[clear] <= truth[clear] + 1e-6), f"{name} {geometry}: not enclosing"
            values[geometry] = got
            lost = (truth - got)[near] * 1e3
            wins = ""
            if geometry != "boxes":
                gain = (got - values["boxes"])[near]
                wins = f"{np.mean(gain > 0.005):.0%}"
            rounded = sum(b.core is not None for b in robot.links)
            print(
                f"| {name} | {geometry} | {len(robot.links)} | {rounded} "
                f"| {np.median(lost):.1f} | {np.percentile(lost, 95):.1f} | {wins} "
                f"| {1e3 * np.median(seconds):.0f} |"
            )
    print()


def scenes(names: list[str], seeds: list[int]) -> None:
    print("## Scenes: default run, each geometry")
    print()
    print("| scene | geometry | seed | run (s) | minimum time (s) | hypervolume | clearance (mm) |")
    print("|---|---|---|---|---|---|---|")
    for name in names:
        text = (SCENES / f"{name}.toml").read_text()
        for seed in seeds:
            for geometry in GEOMETRIES:
                source = text.replace("[robot]\n", f'[robot]\ngeometry = "{geometry}"\n', 1)
                scenario = hp.parse_scenario(tomllib.loads(source), SCENES / f"{name}.toml")
                config = hp.PlannerConfig(seed=seed)
                start = time.perf_counter()
                result = hp.plan(**{**scenario.plan_arguments(), "config": config})
                seconds = time.perf_counter() - start
                feasible = result.front.violation == 0
                fastest = np.argmin(np.where(feasible, result.front.objectives[:, 0], np.inf))
                print(
                    f"| {name} | {geometry} | {seed} | {seconds:.2f} "
                    f"| {result.metrics.min_time:.4f} | {result.metrics.hypervolume:.2f} "
                    f"| {1e3 * result.front.clearance[fastest]:.2f} |",
                    flush=True,
                )
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", type=int, default=300)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--arms", nargs="+", default=sorted(ARMS), choices=sorted(ARMS))
    parser.add_argument(
        "--scenes", nargs="+", default=["panda_table", "xarm7_table", "kinova_table"]
    )
    args = parser.parse_args()
    tightness(args.arms, args.configs)
    scenes(args.scenes, args.seeds)


if __name__ == "__main__":
    main()
