"""Reproduce the obstacle-free benchmark of Zhang & Shi (2021), section 5.1.

Plans the time-jerk Pareto front through the four via-points of Gasparetto & Zanotto (2007) with
the paper's kinematic limits (Table IV) and swarm settings, prints our versions of Tables V-VII
and the front statistics next to the figures the paper reports, and writes Figs. 4-10 (plus the
swarm's convergence) as PNG files.

By default the swarm's front is then refined with Ipopt: every member, the fastest and the
smoothest trajectory and a few gap fillers (the hybrid stage, not in the paper; about 4 s). The
script prints the front before and after refinement side by side and draws both in
``fronts_refined.png``. The paper's tables and figures show the refined front; ``--refine none``
gives the swarm's alone.

    python examples/paper_obstacle_free.py --out paper_figures

Everything is computed in SI units and radians; degrees appear only in what is printed and
plotted, for comparison with the paper.
"""

from __future__ import annotations

import argparse
import dataclasses
import textwrap

import numpy as np

import hybridplan as hp
from hybridplan import paper, plotting
from hybridplan.optimize.pareto import spacing, spread
from hybridplan.paper.reproduce import (
    add_run_options,
    refinement_setting,
    refinement_summary,
    refinement_table,
    run_config,
    table,
)

# The benchmark data (deg, as published) and our position limits and interval bounds.
VIA_DEG = paper.VIA_DEG
INTERVAL_BOUNDS = paper.INTERVAL_BOUNDS

# What the paper reports in its text (section 5.1).
PAPER_TIME = (8.722, 15.072)  # s
PAPER_JERK = (29.26, 153.41)  # deg/s^3
PAPER_SP = 1.0854
PAPER_DELTA = 0.8927
SARAVANAN_DELTA = {"NSGA-II": 0.80147, "MODE": 0.9854}
PAPER_RUN_TIME = 43.286  # s
PAPER_SELECTED = 51  # counted from 1
PAPER_SELECTED_MEMBERSHIP = 1.0


def _not_available(table: str) -> str:
    return f"paper values not available (its {table} is an image we do not have)"


RAD2DEG = float(np.rad2deg(1.0))


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        description="Reproduce Zhang & Shi (2021) section 5.1 (obstacle-free PUMA560 benchmark).",
    )
    add_run_options(p, refine_default="all")
    p.add_argument(
        "--no-time-scaling",
        dest="time_scaling",
        action="store_false",
        help="the paper's plain CMOPSO: do not offer the repository time-scaled copies "
        "of the particles, no particles led by the fastest member, and the grid's trimming "
        "of the repository instead of the hypervolume's (hybridplan additions, on by default)",
    )
    p.add_argument(
        "--shape",
        action="store_true",
        help="shape freedom (not in the paper): the jerk-step family beside the paper's; prints "
        "both families' minimum times and the front of both, draws fronts_shape.png",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing; only write the figures")
    return p


def _shape_report(result: hp.PlanResult) -> list[str]:
    """Both families side by side: minimum times and the front of both families."""
    shape = result.shape
    assert shape is not None
    lines = [
        "",
        "Shape freedom (not in the paper): the jerk-step family beside the paper's",
        "-" * 86,
        f"minimum time: paper family {shape.paper_min_time:.4f} s, jerk-step family "
        f"{shape.min_time:.4f} s ({100 * (1 - shape.min_time / shape.paper_min_time):.1f} % "
        f"faster; physical limit 7.665 s, benchmarks/bench_shape.py)",
        f"hypervolume: paper front {result.metrics.hypervolume:.4f}, front of both families "
        f"{shape.hypervolume:.4f} s*rad/s^3 (same reference point)",
        f"{len(shape.solves)} solves in {result.timings['shape']:.2f} s, "
        f"{int(np.sum(shape.steps))} steps",
        "",
        "  #  family      T [s]   S2 [deg/s^3]",
    ]
    for i, ((t, s2), family) in enumerate(zip(shape.objectives, shape.family), start=1):
        mark = "  <- selected" if i - 1 == shape.selected else ""
        lines.append(f"{i:>3}  {family.value:<9} {t:7.3f}  {np.rad2deg(s2):12.3f}{mark}")
    return lines


def _time_labels(n_via: int) -> list[str]:
    """Names of the n + 2 times t0, tv1, t1, ..., t_{n-2}, tv2, t_{n-1}."""
    real = [f"t{i}" for i in range(n_via)]
    return [real[0], "tv1", *real[1:-1], "tv2", real[-1]]


def _time_average(t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Time average of ``|values|`` ``(k, dof)`` over samples ``t`` ``(k,)`` (trapezoid rule)."""
    return np.trapezoid(np.abs(values), t, axis=0) / (t[-1] - t[0])


def _report(
    result: hp.PlanResult,
    args: argparse.Namespace,
    limits: hp.Limits,
    member: int,
    trajectory: hp.ViaPointSpline,
) -> list[str]:
    front, metrics = result.front, result.metrics
    out: list[str] = []
    say = out.append
    n_feasible = int(np.sum(front.violation == 0))

    say("hybridplan: Zhang & Shi (2021), section 5.1, comparative test without obstacles")
    say("=" * 86)
    say(f"via-points: {VIA_DEG.shape[0]} (deg, Gasparetto & Zanotto 2007), 2 free virtual points")
    say("limits: paper Table IV (velocity, acceleration, jerk), position +-180 deg (ours)")
    say(
        f"swarm {args.swarm}, repository {args.repository}, iterations {args.iterations}, "
        f"seed {args.seed}"
    )
    say(
        "time-scaled copies offered to the repository: "
        + (
            f"yes, {hp.SwarmConfig.fast_leaders:.0%} of the particles led by the fastest "
            "member and the repository trimmed by hypervolume contribution (not in the paper; "
            "--no-time-scaling turns all three off)"
            if args.time_scaling
            else "no (the paper's plain CMOPSO)"
        )
    )
    say(
        f"interval bounds [{INTERVAL_BOUNDS[0]}, {INTERVAL_BOUNDS[1]}] s for each of the "
        f"{front.intervals.shape[1]} intervals (ours; the paper does not state them)"
    )
    say(refinement_setting(args.refine))
    say(
        f"run time: {result.timings['total']:.3f} s (swarm {result.timings['swarm']:.3f} s, "
        f"refinement {result.timings['refinement']:.3f} s), {result.evaluations} evaluations"
    )
    if result.success:
        say(f"status: {n_feasible} of {len(front)} front members feasible")
    else:
        say(f"status: FAILED: {result.message}")
    if front.violation[member] != 0:
        say(
            f"NOTE: no member is feasible; the tables show the least violating one "
            f"(member {member + 1}, cv = {front.violation[member]:.3g})"
        )
    elif member != 0:
        say(
            f"NOTE: the shortest members are infeasible; the tables show member {member + 1}, "
            "the shortest feasible one"
        )
    say("")
    say("Members are numbered from 1 in order of increasing duration, as in the paper.")
    say("")

    # Table V ----------------------------------------------------------------------------------
    names = _time_labels(VIA_DEG.shape[0])
    h = trajectory.intervals
    rows = [[f"{names[i]} -> {names[i + 1]}", f"{h[i]:.4f}", "n/a"] for i in range(h.shape[0])]
    rows.append(["total T", f"{trajectory.duration:.4f}", f"{PAPER_TIME[0]:.3f}"])
    say(f"Table V. Time intervals of the minimum-time member (member {member + 1}), s")
    say(table(["interval", "ours (s)", "paper (s)"], rows))
    say(f"  Per interval: {_not_available('Table V')}.")
    say("  The total is the paper's minimum time, given in its text.")
    say("")

    # Table VI ---------------------------------------------------------------------------------
    peak = front.extrema.peak[member] * RAD2DEG  # (4, dof) deg
    bounds = np.stack([limits.velocity, limits.acceleration, limits.jerk]) * RAD2DEG
    headers = ["joint"]
    for q in ("v", "a", "j"):
        headers += [f"max |{q}|", f"{q} limit", "use %"]
    rows = []
    for j in range(peak.shape[1]):
        row = [f"J{j + 1}"]
        for order in (1, 2, 3):
            value, bound = peak[order, j], bounds[order - 1, j]
            row += [f"{value:.3f}", f"{bound:.0f}", f"{100.0 * value / bound:.1f}"]
        rows.append(row)
    say(f"Table VI. Maximum kinematic values of member {member + 1}, exact extrema over the")
    say("whole motion: velocity v (deg/s), acceleration a (deg/s^2), jerk j (deg/s^3)")
    say(table(headers, rows))
    say(f"  {_not_available('Table VI')}.")
    say("")

    # Table VII --------------------------------------------------------------------------------
    samples = trajectory.sample(1e-3)
    means = [
        _time_average(samples.t, d) * RAD2DEG
        for d in (samples.velocity, samples.acceleration, samples.jerk)
    ]
    rows = [[f"J{j + 1}", *(f"{m[j]:.3f}" for m in means)] for j in range(trajectory.dof)]
    say(f"Table VII. Mean kinematic values of member {member + 1}, time averages of the")
    say("moduli sampled every 1 ms: v (deg/s), a (deg/s^2), j (deg/s^3)")
    say(table(["joint", "mean |v|", "mean |a|", "mean |j|"], rows))
    say(f"  {_not_available('Table VII')}.")
    say("")

    # Front statistics -------------------------------------------------------------------------
    ok = front.violation == 0
    F_deg = front.objectives[ok] * np.array([1.0, RAD2DEG])  # (s, deg/s^3) as in the paper
    sel = result.selected
    sel_t, sel_j = front.objectives[sel, 0], front.objectives[sel, 1] * RAD2DEG
    in_paper_range = F_deg[F_deg[:, 0] <= PAPER_TIME[1]]
    if F_deg.shape[0]:
        sp_deg = spacing(F_deg)
        delta = spread(F_deg)
        time_range = f"{F_deg[:, 0].min():.3f} - {F_deg[:, 0].max():.3f}"
        jerk_range = f"{F_deg[:, 1].min():.2f} - {F_deg[:, 1].max():.2f}"
    else:
        sp_deg, delta, time_range, jerk_range = float("nan"), None, "n/a", "n/a"
    short_range = (
        f"{in_paper_range[:, 1].min():.2f} - {in_paper_range[:, 1].max():.2f}"
        if in_paper_range.shape[0]
        else "n/a"
    )
    saravanan = ", ".join(f"{k} {v}" for k, v in SARAVANAN_DELTA.items())
    rows = [
        ["duration range T (s)", time_range, f"{PAPER_TIME[0]} - {PAPER_TIME[1]}"],
        ["jerk index range S2 (deg/s^3)", jerk_range, f"{PAPER_JERK[0]} - {PAPER_JERK[1]}"],
        [f"  S2 range of members with T <= {PAPER_TIME[1]} s", short_range, ""],
        ["SP, raw (s, deg/s^3)", f"{sp_deg:.4f}", f"{PAPER_SP}"],
        ["SP, normalised objectives", f"{metrics.sp_normalized:.4f}", "n/a"],
        [
            "Delta, raw (s, deg/s^3), no reference",
            "n/a" if delta is None else f"{delta.delta:.4f}",
            f"{PAPER_DELTA}",
        ],
        ["  (Saravanan et al.)", "", saravanan],
        ["Delta, normalised, no reference", f"{metrics.delta_normalized:.4f}", "n/a"],
        ["hypervolume, normalised", f"{metrics.hypervolume_normalized:.4f}", "n/a (not used)"],
        ["members on the front (feasible)", f"{len(front)} ({n_feasible})", "n/a"],
        ["selected member (from 1)", f"{sel + 1}", f"{PAPER_SELECTED}"],
        ["  its membership u", f"{front.membership[sel]:.4f}", f"{PAPER_SELECTED_MEMBERSHIP:g}"],
        ["  its duration T (s)", f"{sel_t:.3f}", "n/a"],
        ["  its jerk index S2 (deg/s^3)", f"{sel_j:.2f}", "n/a"],
        ["run time (s)", f"{result.timings['total']:.3f}", f"{PAPER_RUN_TIME}"],
    ]
    say("Pareto front and run, ours against the paper's reported figures")
    say(table(["quantity", "ours", "paper"], rows))
    say("  Delta is computed without a reference front: d_f = d_l = 0 in eq. (17).")
    say("  S2 is computed in rad/s^3 and multiplied by 180/pi for display. Raw SP and Delta")
    say("  use (s, deg/s^3) like the paper; the normalised ones scale both objectives to [0, 1]")
    say("  over the front.")
    say(
        f"  Hypervolume: reference point T = {metrics.reference_point[0]:g} s, S2 = sum of the "
        f"jerk limits ({metrics.reference_point[1] * RAD2DEG:g} deg/s^3);"
    )
    say("  divided by the area of the box from the ideal point (sum of lower interval bounds, 0).")
    if result.swarm_metrics is not None:
        say("")
        say(_comparison(result))
    return out


def _comparison(result: hp.PlanResult) -> str:
    """The swarm's front against the refined one."""
    return "\n".join(
        [
            "Refinement: the swarm's front and the hybrid (refined) one",
            refinement_table(result),
            textwrap.fill(
                "refinement: "
                + refinement_summary(result.refinements, result.timings["refinement"]),
                width=90,
                initial_indent="  ",
                subsequent_indent="    ",
            ),
            "  Both fronts are measured alike (feasible members, the same reference point); SP",
            "  and Delta normalise each front over its own range, which the refinement can widen.",
        ]
    )


def _note(result: hp.PlanResult, limits: hp.Limits, member: int, refine: str) -> list[str]:
    front = result.front
    t_min = front.objectives[member, 0]
    bounds = np.stack([limits.velocity, limits.acceleration, limits.jerk])
    use = front.extrema.peak[member, 1:] / bounds  # (3, dof)
    order, joint = np.unravel_index(int(np.argmax(use)), use.shape)
    top = f"{100.0 * use[order, joint]:.1f} % of the {('velocity', 'acceleration', 'jerk')[order]}"
    lines = [
        "Why our numbers differ from the paper's",
        "  * Range: each of our 5 intervals may run from 0.05 s to 5 s, so the front continues",
        "    to T = 25 s (all intervals at the upper bound), its low-jerk end. The paper's front",
        f"    stops at {PAPER_TIME[1]} s, so its interval bounds were probably tighter; they are",
        f"    not stated. The row 'S2 range of members with T <= {PAPER_TIME[1]} s' compares like",
        "    with like.",
        "  * Limits: we bound |v|, |a| and |j| by their exact extrema over every knot span. The",
        "    paper does not say how it checks them (it attributes the control-point bound to",
        "    Gasparetto & Zanotto). Both usual shortcuts err: the control-point hull is",
        "    conservative and lengthens the minimum time; sampling misses peaks between samples",
        "    and lets violating trajectories through.",
        f"  * Minimum time: our shortest member ({t_min:.3f} s) reaches at most {top}",
        f"    limit of joint {joint + 1}.",
        *_minimum_time_note(use[order, joint] >= 0.999, refine, _is_anchor(result, t_min)),
        "  * Jerk index: we use S2 = sum_i sqrt(1/T * integral of jerk_i^2 dt), computed exactly",
        "    in rad/s^3 and multiplied by 180/pi. The paper reports deg/s^3 but states neither",
        "    its conversion nor its quadrature, so its jerk scale may differ from ours.",
        "  * SP and Delta depend on the units and on how far the front extends, so they compare",
        "    only roughly. Run time depends on hardware and implementation, and the paper states",
        "    neither.",
    ]
    return lines


def _is_anchor(result: hp.PlanResult, duration: float) -> bool:
    """Whether a member of this duration (s) is the refinement's accepted fastest anchor."""
    return any(
        r.kind is hp.SolveKind.ANCHOR
        and r.minimised == "time"
        and r.accepted
        and abs(r.after[0] - duration) <= 1e-9
        for r in result.refinements
    )


def _minimum_time_note(active: bool, refine: str, anchor: bool) -> list[str]:
    if active:
        lines = ["    A limit is active there (necessary for minimum time, not sufficient)."]
        if anchor:
            lines += ["    The member is Ipopt's fastest trajectory, a local optimum."]
        return lines
    if refine == "all":
        return [
            "    No limit is active there: Ipopt's fastest trajectory was not accepted (see the",
            "    refinement summary above for why), so the minimum time is not reached.",
        ]
    return [
        "    No limit is active there, so the swarm has not reached the true minimum time",
        "    under our limits. Both shortest times, ours and the paper's, are swarm results",
        "    and not optima; --refine all (the default) closes the gap with Ipopt.",
    ]


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    via = paper.via()
    limits = paper.limits()
    config = run_config(args, time_scaling=args.time_scaling)
    if args.shape:
        config = dataclasses.replace(config, shape=hp.ShapeConfig())
    result = hp.plan(via, limits=limits, config=config)
    front = result.front

    # The paper's Table V-VII and Figs. 7-10 show the minimum-time member: the first feasible
    # one, the front being sorted by duration (the least violating one if none is feasible).
    feasible = np.flatnonzero(front.violation == 0)
    member = int(feasible[0]) if feasible.size else int(np.argmin(front.violation))
    trajectory = hp.ViaPointSpline(via, front.intervals[member], config.virtual_points)

    # (file, what it shows, figure); written one at a time so only one is alive at once.
    figures = [
        ("front.png", "Fig. 4, Pareto front", lambda: plotting.plot_front(front, result.selected)),
        (
            "membership.png",
            "Fig. 5, fuzzy membership",
            lambda: plotting.plot_membership(front, result.selected),
        ),
        (
            "relative_gaps.png",
            "Fig. 6, relative distances",
            lambda: plotting.plot_relative_gaps(front),
        ),
    ]
    for order, name in enumerate(("angle", "velocity", "acceleration", "jerk")):
        figures.append(
            (
                f"joint_{name}.png",
                f"Fig. {7 + order}, joint {name}, minimum time",
                lambda order=order: plotting.plot_joints(trajectory, limits, order=order),
            )
        )
    figures.append(
        (
            "convergence.png",
            "swarm convergence (not in the paper)",
            lambda: plotting.plot_history(result.history),
        )
    )
    if result.swarm_front is not None:
        figures.append(
            (
                "fronts_refined.png",
                "front before and after refinement (not in the paper)",
                lambda: plotting.plot_refinement(result),
            )
        )
    if result.shape is not None:
        figures.append(
            (
                "fronts_shape.png",
                "front of both families with shape freedom (not in the paper)",
                lambda: plotting.plot_shape_front(result),
            )
        )
    written = []
    for name, caption, make in figures:
        path = args.out / name
        plotting.save_figure(make(), path)
        written.append((path, caption))

    if not args.quiet:
        lines = _report(result, args, limits, member, trajectory)
        lines += ["", *_note(result, limits, member, args.refine), ""]
        if result.shape is not None:
            lines += [*_shape_report(result), ""]
        lines += [f"Figures written to {args.out}:"]
        width = max(len(p.name) for p, _ in written)
        lines += [f"  {p.name.ljust(width)}  {caption}" for p, caption in written]
        print("\n".join(lines))
    return 0 if result.success else 1


if __name__ == "__main__":
    raise SystemExit(main())
