"""Reproduce the obstacle test of Zhang & Shi (2021), section 5.2, on three scenes of our own.

The paper plans the PUMA560 through the section 5.1 via-points among 1, 2 and 3 convex obstacles
(its Fig. 11, cases a-c; in case c the arm ends at (120, 60, 60, 100, 40, 90) deg instead of the
last via-point). It gives neither the obstacles' sizes nor their positions, so the scenes here
are ours, designed so that the obstacles matter: the obstacle-free optimum collides with every
obstacle of its scene, the via configurations stay clear, and collision-free trajectories
still exist. The script checks and prints those three properties per scene, plans with the
obstacles, compares with the obstacle-free run and writes the paper's Figs. 11-16 as PNG files.

By default the selected member of each run is refined with Ipopt (the hybrid stage, not in the
paper); the script prints each scene's front before and after refinement side by side and draws
both in ``scene_<key>_fronts_refined.png``. ``--refine all`` refines every member (about a second
per member with obstacles), ``--refine none`` gives the swarm's fronts alone.

    python examples/paper_obstacles.py --out obstacle_figures

Everything is computed in SI units and radians; degrees appear only in what is printed and
plotted, for comparison with the paper.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import hybridplan as hp
from hybridplan import paper, plotting
from hybridplan.collision import CollisionChecker
from hybridplan.collision.shapes import Box, Cylinder, Sphere
from hybridplan.paper.reproduce import (
    add_run_options,
    refinement_setting,
    refinement_summary,
    refinement_table,
    run_config,
    table,
)

RAD2DEG = float(np.rad2deg(1.0))
INTERVAL_BOUNDS = paper.INTERVAL_BOUNDS
END_C_DEG = paper.SCENE_C_END_DEG  # the paper's final configuration, case (c)

# What the paper reports in its text for section 5.2: the front ranges of case (c) only.
PAPER_C_TIME = (9.233, 19.460)  # s
PAPER_C_JERK = (13.868, 126.250)  # deg/s^3


@dataclass(frozen=True)
class Scene:
    """One obstacle case: a key ("a", "b", "c"), a title, the obstacles (m, world frame at the
    robot base) and whether the last via-point is replaced by ``END_C_DEG``."""

    key: str
    title: str
    obstacles: tuple
    new_end: bool = False


# How the scenes were designed. The obstacle-free optimum (the selected trajectory of
# hp.plan(via, limits=paper.limits()) at the default settings, seed 0) was sampled at 600-1000
# instants; candidate obstacles were placed on and around the points its links sweep (the wrist
# swinging low at t ~ 7 s, the upper arm passing x ~ 0.45 m at t ~ 3-4 s) and kept when
#   * the free optimum penetrates them by 1-6 cm (CollisionChecker.distances),
#   * every via configuration stays more than 5 cm away (the planner rejects a scene whose
#     via-points collide: no trajectory through them can avoid it), and
#   * a good share of 200-800 random interval vectors (log-uniform in the interval bounds; the
#     path depends only on the intervals' ratios, never on a uniform time scale) still clears
#     all the obstacles of the scene, so that the swarm has something to find: about 32 % in
#     scene (a), 9 % in (b) and 20 % in (c). Each obstacle alone also removes paths that the
#     others leave (in (b) the box alone leaves 18 %, the sphere alone 32 %).
# Obstacles on the last segment of scene (c)'s free optimum (the forearm near (0.16, 0.01,
# 0.45) at t ~ 11 s, the elbow above the shoulder) failed the third test: a cylinder there left
# no sampled path clear (the planner found nothing either), and smaller or shifted ones left at
# most 5 %. Scene (c)'s third obstacle is therefore a post in the wrist's low swing, 0.23 m
# from the sphere. The planner then succeeds on all three scenes at the default settings.
SCENES = {
    "a": Scene("a", "one obstacle", paper.obstacle_scene("a")[1]),
    "b": Scene("b", "two obstacles", paper.obstacle_scene("b")[1]),
    "c": Scene(
        "c",
        "three obstacles, end at (120, 60, 60, 100, 40, 90) deg",
        paper.obstacle_scene("c")[1],
        new_end=True,
    ),
}


def _scene_list(text: str) -> list[str]:
    keys = [k.strip() for k in text.split(",") if k.strip()]
    unknown = [k for k in keys if k not in SCENES]
    if not keys or unknown:
        raise argparse.ArgumentTypeError(
            f"expected a comma-separated subset of {','.join(SCENES)}, got {text!r}"
        )
    return list(dict.fromkeys(keys))


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description="Reproduce Zhang & Shi (2021) section 5.2 (PUMA560 among obstacles).",
    )
    add_run_options(
        p,
        refine_default="selected",
        refine_note="; with obstacles 'all' takes 5-20 s per scene at the paper's settings "
        "(about 0.1 s per member)",
    )
    p.add_argument(
        "--scenes",
        type=_scene_list,
        default=list(SCENES),
        help="comma-separated scenes to run (default a,b,c)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing; only write the figures")
    return p


def _via(scene: Scene) -> np.ndarray:
    via = paper.via()
    if scene.new_end:
        via[-1] = np.deg2rad(END_C_DEG)
    return via


def _describe(obstacle: object) -> str:
    def vec(v: np.ndarray) -> str:
        return "(" + ", ".join(f"{x:.3f}" for x in v) + ")"

    if isinstance(obstacle, Sphere):
        return f"Sphere    radius {obstacle.radius:.3f}, centre {vec(obstacle.center)}"
    if isinstance(obstacle, Box):
        size = " x ".join(f"{x:.3f}" for x in obstacle.size)
        turned = "axis-aligned" if np.allclose(obstacle.rotation, np.eye(3)) else "rotated"
        return f"Box       {size}, centre {vec(obstacle.center)}, {turned}"
    if isinstance(obstacle, Cylinder):
        axis = "(" + ", ".join(f"{x:.3g}" for x in obstacle.rotation[:, 2] + 0.0) + ")"
        return (
            f"Cylinder  radius {obstacle.radius:.3f}, length {obstacle.length:.3f}, "
            f"centre {vec(obstacle.center)}, axis {axis}"
        )
    return repr(obstacle)


@dataclass(frozen=True)
class Verification:
    """The three design properties of a scene, measured."""

    free_distance: float  # m, smallest sampled distance of the free optimum (< 0: collides)
    free_certified: float  # m, certified lower bound over its continuous motion
    free_time: float  # s, when the smallest sampled distance occurs
    free_pair: tuple[str, int]  # (link name, obstacle number from 1) of that sample
    per_obstacle: np.ndarray  # (O,) m, the free optimum's smallest distance to each obstacle
    via_clearance: np.ndarray  # (n,) m, each via configuration's distance to the obstacles

    @property
    def free_collides(self) -> bool:
        return self.free_distance < 0.0

    @property
    def all_active(self) -> bool:
        return bool(np.all(self.per_obstacle < 0.0))


def _verify(
    robot: hp.Robot, links: tuple, scene: Scene, via: np.ndarray, free: hp.ViaPointSpline
) -> Verification:
    checker = CollisionChecker(robot, scene.obstacles, links)
    t = np.linspace(0.0, free.duration, 1000)
    Q = free(t)
    found = checker.distances(Q)
    k = int(np.argmin(found.distance))
    cert = checker.clearance(free.coeffs[None], free.intervals[None]).certified[0]
    per = [CollisionChecker(robot, [o], links).distances(Q).distance.min() for o in scene.obstacles]
    return Verification(
        free_distance=float(found.distance[k]),
        free_certified=float(cert),
        free_time=float(t[k]),
        free_pair=(links[int(found.link[k])].name, int(found.obstacle[k]) + 1),
        per_obstacle=np.array(per),
        via_clearance=checker.distances(via).distance,
    )


def _feasible_ranges(front: hp.Front) -> tuple[np.ndarray, str, str]:
    F = front.objectives[front.violation == 0] * np.array([1.0, RAD2DEG])
    if not F.shape[0]:
        return F, "n/a", "n/a"
    return (
        F,
        f"{F[:, 0].min():.3f} - {F[:, 0].max():.3f}",
        f"{F[:, 1].min():.2f} - {F[:, 1].max():.2f}",
    )


def _mm(x: float) -> str:
    return f"{1e3 * x:+.1f}" if np.isfinite(x) else "n/a (no obstacle)"


def _report(
    scene: Scene,
    result: hp.PlanResult,
    free: hp.PlanResult,
    check: Verification,
) -> list[str]:
    out: list[str] = []
    say = out.append
    front, sel = result.front, result.selected
    n_ok = int(np.sum(front.violation == 0))
    n_free_ok = int(np.sum(free.front.violation == 0))

    say(f"Scene ({scene.key}): {scene.title}")
    say("-" * 86)
    say("obstacles (m, world frame at the robot base):")
    for i, o in enumerate(scene.obstacles, start=1):
        say(f"  {i}. {_describe(o)}")
    say("verification of the scene design:")
    link, obstacle = check.free_pair
    say(
        f"  obstacle-free optimum (T = {free.trajectory.duration:.3f} s) collides: "
        f"{'yes' if check.free_collides else 'NO'}; min distance {_mm(check.free_distance)} mm "
        f"at t = {check.free_time:.2f} s"
    )
    say(
        f"    ({link} / obstacle {obstacle}; 1000 samples), certified over the motion "
        f"{_mm(check.free_certified)} mm"
    )
    per = ", ".join(f"{i}: {_mm(d)}" for i, d in enumerate(check.per_obstacle, start=1))
    say(f"  every obstacle cuts the free optimum's path: {'yes' if check.all_active else 'NO'}")
    say(f"    (its min distance to each obstacle, mm: {per})")
    via = ", ".join(f"q{i}: {_mm(d)}" for i, d in enumerate(check.via_clearance))
    clear = bool(np.all(check.via_clearance > 0))
    say(f"  via configurations clear: {'yes' if clear else 'NO'}; clearance (mm) {via}")
    if result.success:
        say(f"  planner: {n_ok} of {len(front)} front members collision-free and within limits")
    else:
        say(f"  planner: FAILED: {result.message}")
    say("")

    F, time_range, jerk_range = _feasible_ranges(front)
    Ff, free_time_range, free_jerk_range = _feasible_ranges(free.front)
    paper_time = f"{PAPER_C_TIME[0]} - {PAPER_C_TIME[1]}" if scene.key == "c" else "n/a"
    paper_jerk = f"{PAPER_C_JERK[0]} - {PAPER_C_JERK[1]}" if scene.key == "c" else "n/a"
    rows = [
        ["duration range T (s)", time_range, free_time_range, paper_time],
        ["jerk index range S2 (deg/s^3)", jerk_range, free_jerk_range, paper_jerk],
    ]
    if scene.key == "c":

        def short(G: np.ndarray) -> str:
            G = G[G[:, 0] <= PAPER_C_TIME[1]]
            return f"{G[:, 1].min():.2f} - {G[:, 1].max():.2f}" if G.shape[0] else "n/a"

        rows.append(
            [f"  S2 range of members with T <= {PAPER_C_TIME[1]} s", short(F), short(Ff), ""]
        )

    def selected_rows(r: hp.PlanResult) -> list[str]:
        s = r.selected
        return [
            f"{s + 1}",
            f"{r.front.objectives[s, 0]:.3f}",
            f"{r.front.objectives[s, 1] * RAD2DEG:.2f}",
            f"{r.front.membership[s]:.4f}",
        ]

    sel_rows, free_rows = selected_rows(result), selected_rows(free)
    rows += [
        [
            "members on the front (feasible)",
            f"{len(front)} ({n_ok})",
            f"{len(free.front)} ({n_free_ok})",
            "n/a",
        ],
        ["selected member (from 1)", sel_rows[0], free_rows[0], "n/a"],
        ["  its duration T (s)", sel_rows[1], free_rows[1], "n/a"],
        ["  its jerk index S2 (deg/s^3)", sel_rows[2], free_rows[2], "n/a"],
        [
            "  its certified clearance (mm)",
            f"{1e3 * result.clearance:.1f}",
            f"{1e3 * check.free_certified:.1f} (collides)"
            if check.free_certified < 0
            else f"{1e3 * check.free_certified:.1f}",
            "n/a",
        ],
        ["  its membership u", sel_rows[3], free_rows[3], "n/a"],
        [
            "run time (s)",
            f"{result.timings['total']:.3f}",
            f"{free.timings['total']:.3f}",
            "n/a",
        ],
        ["evaluations", f"{result.evaluations}", f"{free.evaluations}", "n/a"],
    ]
    say(f"Pareto front of scene ({scene.key}), with the obstacles and without, and the paper")
    say(table(["quantity", "obstacles", "obstacle-free", "paper"], rows))
    if scene.key == "c":
        say("  The paper's column: the ranges its text gives for case (c), with its own (unknown)")
        say("  obstacles; nothing else is stated for section 5.2.")
    else:
        say(f"  The paper gives no numbers for case ({scene.key}), only its Fig. 11.")
    if F.shape[0] and Ff.shape[0]:
        d_min = F[:, 0].min() - Ff[:, 0].min()
        d_sel = front.objectives[sel, 0] - free.front.objectives[free.selected, 0]
        d_jerk = (front.objectives[sel, 1] - free.front.objectives[free.selected, 1]) * RAD2DEG
        say(
            f"  Cost of avoiding the obstacles: minimum time {d_min:+.3f} s "
            f"({100.0 * d_min / Ff[:, 0].min():+.1f} %);"
        )
        say(f"  selected member {d_sel:+.3f} s, S2 {d_jerk:+.2f} deg/s^3 (fuzzy selection).")
    if result.swarm_metrics is not None:
        say("")
        say(f"Refinement of scene ({scene.key}): the swarm's front and the hybrid (refined) one")
        say(refinement_table(result))
        for name, run in (("with the obstacles", result), ("obstacle-free run", free)):
            summary = refinement_summary(run.refinements, run.timings["refinement"])
            say(_wrap(f"{name}: {summary}"))
    return out


def _wrap(text: str) -> str:
    return textwrap.fill(text, width=90, initial_indent="  ", subsequent_indent="    ")


def _note(margin: float, refine: str) -> list[str]:
    refinement = [
        "  * Refinement: Ipopt polishes a member within its duration (least jerk with S1 no",
        "    longer), with the exact limits and the certified clearance; a result replaces the",
        "    member only when the exact check passes and it is no worse in both objectives.",
        "    Members that hug an obstacle are often kept (the summaries count why). The",
        "    obstacle-free column is refined alike.",
    ]
    return [
        "Notes",
        "  * The paper publishes no obstacle data for section 5.2 (sizes and positions appear",
        "    only in its Fig. 11, which we do not have) and no run time; its text gives only the",
        "    front ranges of case (c). The scenes above are ours, so no number here is directly",
        "    comparable with the paper's: the (c) ranges are shown for orientation.",
        "  * Range: each of our 5 intervals may run from 0.05 s to 5 s, so our fronts continue to",
        "    T = 25 s, the low-jerk end; the paper's case (c) front stops at 19.46 s (its interval",
        "    bounds are not stated). The row 'S2 range of members with T <= 19.46 s' compares",
        "    like with like.",
        "  * The planner varies only the time intervals: the via-points are fixed, so a trajectory",
        "    avoids an obstacle only through the shape the intervals give the spline between",
        "    via-points. This is the limitation the paper itself notes (few, simple obstacles).",
        f"  * Clearance: a member is feasible when its certified clearance exceeds the margin "
        f"({1e3 * margin:g} mm",
        "    here, PlannerConfig's default), a lower bound on the link-obstacle distance over the",
        "    whole continuous motion, not only at samples. With a zero margin the fastest members",
        "    skim the obstacles by millimetres; a real cell would set PlannerConfig.margin.",
        "  * The link boxes' cross sections are estimates (hybridplan.robot.puma560), the static",
        "    pedestal is not modelled, and the tool is the wrist centre (Corke's PUMA560 model):",
        "    the end-effector path in the figures is the wrist centre's.",
        "  * The paper's limits are checked exactly (Table IV, as in section 5.1); the paper's",
        "    Figs. 13-16 show case (c) only, we draw them for every scene.",
        *(refinement if refine != "none" else []),
    ]


def _figures(
    scene: Scene,
    robot: hp.Robot,
    links: tuple,
    limits: hp.Limits,
    result: hp.PlanResult,
    free: hp.PlanResult,
    margin: float,
    out: Path,
) -> list[tuple[Path, str]]:
    label = "selected, with obstacles" if result.success else "least violating (infeasible)"
    pair = [(result.trajectory, label), (free.trajectory, "obstacle-free optimum")]
    checker = CollisionChecker(robot, scene.obstacles, links)
    free_cert = checker.clearance(free.trajectory.coeffs[None], free.trajectory.intervals[None])
    k = scene.key
    figures = [
        (
            f"scene_{k}_path3d.png",
            f"Fig. 11({k}), end-effector path, arm and obstacles",
            lambda: plotting.plot_path_3d(robot, links, pair, scene.obstacles, instants=5),
        ),
        (
            f"scene_{k}_xyz.png",
            f"Fig. 12 ({k}), end-effector x, y, z of the selected trajectory",
            lambda: plotting.plot_cartesian(robot, result.trajectory),
        ),
        (
            f"scene_{k}_joints.png",
            f"Figs. 13-16 ({k}), joint angle, velocity, acceleration, jerk",
            lambda: plotting.plot_joint_kinematics(result.trajectory, limits),
        ),
        (
            f"scene_{k}_clearance.png",
            f"distance to the obstacles over time ({k}; not in the paper)",
            lambda: plotting.plot_clearance(
                checker,
                pair,
                margin,
                certified=[result.clearance, float(free_cert.certified[0])],
            ),
        ),
    ]
    if result.swarm_front is not None:
        figures.append(
            (
                f"scene_{k}_fronts_refined.png",
                f"front before and after refinement ({k}; not in the paper)",
                lambda: plotting.plot_refinement(
                    result, "Pareto front with obstacles, before and after the Ipopt refinement"
                ),
            )
        )
    written = []
    for name, caption, make in figures:
        path = out / name
        plotting.save_figure(make(), path)
        written.append((path, caption))
    return written


def _progress(scene: str):
    """A refinement callback printing a line to stderr every 10 solves (a second each here)."""
    done = []

    def report(record) -> None:
        done.append(record.accepted)
        if len(done) % 10 == 0:
            print(
                f"scene ({scene}): {len(done)} refinement solves, {sum(done)} accepted",
                file=sys.stderr,
                flush=True,
            )

    return report


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    robot = hp.puma560()
    links = robot.links  # the PUMA560 carries its boxes (hybridplan.robot.puma560_link_boxes)
    limits = paper.limits()
    config = run_config(args)
    lines = [
        "hybridplan: Zhang & Shi (2021), section 5.2, test with obstacles (PUMA560)",
        "=" * 86,
        "via-points: Gasparetto & Zanotto (2007), as in section 5.1; limits: paper Table IV,",
        "position +-180 deg (ours); link boxes: hybridplan.robot.puma560_link_boxes()",
        f"swarm {args.swarm}, repository {args.repository}, iterations {args.iterations}, "
        f"seed {args.seed}; margin {1e3 * config.margin:g} mm; interval bounds "
        f"[{INTERVAL_BOUNDS[0]}, {INTERVAL_BOUNDS[1]}] s (ours)",
        refinement_setting(args.refine),
        "The obstacle-free run uses the same settings; distances are in mm, negative is a",
        "penetration depth. Members are numbered from 1 in order of increasing duration.",
        "",
    ]
    free_runs: dict[bool, hp.PlanResult] = {}
    written: list[tuple[Path, str]] = []
    ok = True
    for key in args.scenes:
        scene = SCENES[key]
        via = _via(scene)
        if scene.new_end not in free_runs:
            free_runs[scene.new_end] = hp.plan(via, limits=limits, robot=robot, config=config)
        free = free_runs[scene.new_end]
        check = _verify(robot, links, scene, via, free.trajectory)
        result = hp.plan(
            via,
            scene.obstacles,
            limits=limits,
            robot=robot,
            config=config,
            refine_callback=None if args.quiet else _progress(key),
        )
        ok &= result.success
        lines += [*_report(scene, result, free, check), ""]
        written += _figures(scene, robot, links, limits, result, free, config.margin, args.out)

    if not args.quiet:
        lines += [*_note(config.margin, args.refine), "", f"Figures written to {args.out}:"]
        width = max(len(p.name) for p, _ in written)
        lines += [f"  {p.name.ljust(width)}  {caption}" for p, caption in written]
        print("\n".join(lines))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
