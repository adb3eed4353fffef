"""The examples run (fast settings) and the plotting functions draw what they promise.

Checks are of properties (files, signatures, line counts, plotted values against independent
computations), never of pixels.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import load_script

import hybridplan as hp
from hybridplan import paper, plotting
from hybridplan.errors import InvalidInput
from hybridplan.paper.reproduce import (
    add_run_options,
    refinement_setting,
    refinement_summary,
    refinement_table,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FIGURES = (
    "front.png",
    "membership.png",
    "relative_gaps.png",
    "joint_angle.png",
    "joint_velocity.png",
    "joint_acceleration.png",
    "joint_jerk.png",
    "convergence.png",
)
REFINED_FIGURE = "fronts_refined.png"
COMPARISON = "Refinement: the swarm's front and the hybrid (refined) one"
VIA = paper.via()
LIMITS = paper.limits()


@pytest.fixture(scope="module")
def result(paper_swarm) -> hp.PlanResult:
    return paper_swarm


@pytest.fixture(scope="module")
def refined(paper_hybrid) -> hp.PlanResult:
    return paper_hybrid


def _lines(fig, gid: str, axis: int = 0):
    return [line for line in fig.axes[axis].lines if line.get_gid() == gid]


def _minimum_times(text: str) -> tuple[float, float]:
    """The swarm's and the hybrid minimum time (s) of the printed comparison table."""
    table = text.split(COMPARISON, 1)[1]
    found = re.search(r"^\s*minimum time T \(s\)\s+(\S+)\s+(\S+)\s", table, re.MULTILINE)
    assert found, "no minimum-time row in the comparison"
    return float(found[1]), float(found[2])


# ---------------------------------------------------------------------------- the example script


def test_paper_obstacle_free_runs(tmp_path, capsys):
    """Default settings but the swarm's sizes: every member is refined (--refine all)."""
    script = load_script("paper_obstacle_free")
    out_dir = tmp_path / "figures"
    code = script.main(
        ["--out", str(out_dir), "--swarm", "20", "--iterations", "5", "--repository", "20"]
    )
    assert code == 0
    for name in (*FIGURES, REFINED_FIGURE):
        data = (out_dir / name).read_bytes()
        assert len(data) > len(PNG_SIGNATURE)
        assert data[:8] == PNG_SIGNATURE, name

    text = capsys.readouterr().out
    for header in ("Table V.", "Table VI.", "Table VII.", "t0 -> tv1", "tv2 -> t3", "J6"):
        assert header in text
    assert "paper values not available" in text
    for figure in (
        "8.722",
        "15.072",
        "29.26",
        "153.41",
        "1.0854",
        "0.8927",
        "0.80147",
        "0.9854",
        "43.286",
    ):
        assert figure in text, figure
    assert "d_f = d_l = 0" in text
    assert "swarm 20, repository 20, iterations 5, seed 0" in text
    for name in (*FIGURES, REFINED_FIGURE):
        assert name in text
    assert "refinement: Ipopt, every member plus the fastest and the smoothest" in text
    assert COMPARISON in text
    for row in ("hypervolume (s*rad/s^3)", "SP, normalised", "Delta, normalised"):
        assert row in text.split(COMPARISON, 1)[1], row
    assert re.search(r"refinement: accepted \d+ of \d+ solves \(20 members, 2 anchors", text)
    swarm_time, hybrid_time = _minimum_times(text)
    assert hybrid_time <= swarm_time


def test_paper_obstacle_free_refines_selected_member(tmp_path, capsys):
    script = load_script("paper_obstacle_free")
    argv = ["--out", str(tmp_path), "--swarm", "10", "--iterations", "2", "--repository", "10"]
    assert script.main([*argv, "--refine", "selected"]) == 0
    text = capsys.readouterr().out
    assert "refinement: Ipopt, the selected member only" in text
    assert re.search(r"refinement: accepted [01] of 1 solve \(1 member\)", text)
    swarm_time, hybrid_time = _minimum_times(text)
    assert hybrid_time <= swarm_time
    assert (tmp_path / REFINED_FIGURE).read_bytes()[:8] == PNG_SIGNATURE


def test_paper_obstacle_free_quiet_plain_cmopso(tmp_path, capsys):
    script = load_script("paper_obstacle_free")
    argv = ["--out", str(tmp_path), "--swarm", "10", "--iterations", "2", "--repository", "10"]
    script.main([*argv, "--quiet", "--no-time-scaling", "--refine", "none"])
    assert capsys.readouterr().out == ""
    assert all((tmp_path / name).is_file() for name in FIGURES)
    assert not (tmp_path / REFINED_FIGURE).exists(), "no refinement, no refined front"
    with pytest.raises(SystemExit):
        script.main([*argv, "--refine", "some"])


def test_refined_fronts_figure_draws_both_fronts(refined):
    fig = plotting.plot_refinement(refined)
    (main,) = _lines(fig, "front")  # every member is feasible
    F = refined.front.objectives[refined.front.violation == 0]
    np.testing.assert_array_equal(main.get_xdata(), F[:, 0])
    assert main.get_label().startswith("hybrid front, refined")
    (swarm,) = _lines(fig, "extra-front")
    G = refined.swarm_front.objectives[refined.swarm_front.violation == 0]
    np.testing.assert_array_equal(np.sort(swarm.get_xdata()), np.sort(G[:, 0]))
    assert swarm.get_label() == "swarm front (before refinement)"
    assert "refinement" in fig.axes[0].get_title()
    with pytest.raises(InvalidInput, match="swarm_front"):
        plotting.plot_refinement(object())


# ---------------------------------------------------------------------------- reproduce helpers


def _cells(text: str, label: str) -> list[str]:
    (line,) = [ln for ln in text.splitlines() if ln.strip().startswith(label)]
    return line.strip()[len(label) :].split()


def test_refinement_table_shows_both_fronts(refined):
    text = refinement_table(refined)
    assert text.splitlines()[0].split() == ["quantity", "swarm", "hybrid", "(refined)", "change"]
    # Independent of the metrics: minima and sizes straight from the two fronts.
    for front, column in ((refined.swarm_front, 0), (refined.front, 1)):
        ok = front.violation == 0
        cells = _cells(text, "minimum time T (s)")
        assert float(cells[column]) == pytest.approx(front.objectives[ok, 0].min(), abs=5e-5)
        cells = _cells(text, "minimum jerk index S2 (deg/s^3)")
        expected = np.rad2deg(front.objectives[ok, 1].min())
        assert float(cells[column]) == pytest.approx(expected, abs=5e-4)
        cells = _cells(text, "members on the front (feasible)")
        assert cells[2 * column : 2 * column + 2] == [f"{len(front)}", f"({ok.sum()})"]
    before, after = (float(c) for c in _cells(text, "hypervolume (s*rad/s^3)")[:2])
    assert float(_cells(text, "hypervolume (s*rad/s^3)")[2]) == pytest.approx(
        after - before, abs=1e-4
    )
    with pytest.raises(InvalidInput, match="refine='selected' or 'all'"):
        refinement_table(dataclasses.replace(refined, swarm_metrics=None))


def test_refinement_summary_counts_solves_and_reasons(refined):
    records = list(refined.refinements)
    members = sum(r.kind is hp.SolveKind.MEMBER for r in records)
    member, why, end = records[0], hp.RefineReason, hp.SolveOutcome
    kept = [
        dataclasses.replace(member, accepted=False, reason=reason, outcome=outcome, status=status)
        for reason, outcome, status in (
            (why.INFEASIBLE_RESULT, end.ROUNDS_EXHAUSTED, "Solve_Succeeded"),
            (why.INFEASIBLE_RESULT, end.ROUNDS_EXHAUSTED, "Solve_Succeeded"),
            (why.INFEASIBLE_RESULT, end.SOLVER_FAILED, "Restoration_Failed"),
            (why.NOT_DOMINATING, end.CONVERGED, "Solve_Succeeded"),
        )
    ]
    line = refinement_summary([*records, *kept], 1.5)
    assert "\n" not in line
    accepted = sum(r.accepted for r in records)
    n = len(records) + len(kept)
    assert line.startswith(f"accepted {accepted} of {n} solves ({members + len(kept)} members")
    assert "1.500 s" in line
    iterations = np.median([r.iterations for r in [*records, *kept]])
    assert f"median per solve {iterations:g} solver iterations" in line
    assert "2 x 'infeasible result (rounds exhausted: Solve_Succeeded)'" in line
    assert "1 x 'infeasible result (solver failed: Restoration_Failed)'" in line
    assert "1 x 'not dominating'" in line
    assert refinement_summary([], 0.0) == "no solve (0.000 s)"


def test_add_run_options_refine_default():
    for default in ("none", "selected", "all"):
        parser = argparse.ArgumentParser()
        add_run_options(parser, refine_default=default, refine_note="; slow")
        assert parser.parse_args(["--out", "x"]).refine == default
        assert parser.parse_args(["--out", "x", "--refine", "all"]).refine == "all"
        assert "; slow" in parser.format_help()
    with pytest.raises(InvalidInput, match="refine_default"):
        add_run_options(argparse.ArgumentParser(), refine_default="some")
    assert refinement_setting("none").startswith("refinement: off")
    with pytest.raises(InvalidInput, match="refine"):
        refinement_setting("some")


def test_importing_plotting_does_not_import_matplotlib():
    code = (
        "import sys, hybridplan, hybridplan.plotting; "
        "assert not [m for m in sys.modules if m.startswith('matplotlib')], 'matplotlib imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------------------- plotting


def test_plot_joints_draws_every_joint_and_two_limits_per_joint(result):
    traj = result.trajectory
    for order, bound in ((1, LIMITS.velocity), (2, LIMITS.acceleration), (3, LIMITS.jerk)):
        fig = plotting.plot_joints(traj, LIMITS, order=order)
        assert len(_lines(fig, "joint")) == traj.dof
        limit_lines = _lines(fig, "limit")
        assert len(limit_lines) == 2 * traj.dof
        levels = sorted(float(line.get_ydata()[0]) for line in limit_lines)
        expected = sorted(np.concatenate([-bound, bound]) * 180.0 / np.pi)
        np.testing.assert_allclose(levels, expected)
        assert len(_lines(fig, "via-time")) == VIA.shape[0]
        assert len(_lines(fig, "virtual-time")) == 2
        assert "(s)" in fig.axes[0].get_xlabel()
        assert fig.axes[0].get_legend() is not None


def test_plot_joints_values_and_units(result):
    traj = result.trajectory
    fig = plotting.plot_joints(traj, order=1, deg=False, dt=0.05)
    assert _lines(fig, "limit") == []
    first = _lines(fig, "joint")[0]
    t = np.asarray(first.get_xdata())
    assert t[0] == 0.0 and t[-1] == pytest.approx(traj.duration)
    np.testing.assert_allclose(first.get_ydata(), traj(t, 1)[:, 0])
    assert "rad/s" in fig.axes[0].get_ylabel()

    # Order 0: position limits when given, via-points drawn at the via times.
    fig = plotting.plot_joints(traj, LIMITS, order=0)
    assert len(_lines(fig, "limit")) == 2 * traj.dof
    via_marks = _lines(fig, "via-point")
    np.testing.assert_allclose(via_marks[0].get_ydata(), np.rad2deg(VIA[:, 0]))
    without_position = hp.Limits(LIMITS.velocity, LIMITS.acceleration, LIMITS.jerk)
    assert _lines(plotting.plot_joints(traj, without_position, order=0), "limit") == []


def test_limits_far_beyond_the_motion_stay_off_the_axis_and_are_noted(result):
    traj = result.trajectory
    roomy = hp.Limits(LIMITS.velocity, LIMITS.acceleration, 1000.0 * LIMITS.jerk)
    names = [f"j{i}" for i in range(traj.dof)]
    fig = plotting.plot_joints(traj, roomy, order=3, joint_names=names)
    ax = fig.axes[0]
    low, high = ax.get_ylim()
    curves = np.concatenate([line.get_ydata() for line in _lines(fig, "joint")])
    # The axis spans the curves, not the limits 1000 times farther out.
    assert low <= curves.min() and high >= curves.max()
    assert high - low < 1.2 * (curves.max() - curves.min())
    assert len(_lines(fig, "limit")) == 2 * traj.dof  # drawn, off the axis
    (note,) = [t for t in ax.texts if t.get_gid() == "limit-note"]
    use = np.max(np.abs(traj.sample(0.01).jerk).max(axis=0) / roomy.jerk)
    assert f"{100 * use:.2g} %" in note.get_text()
    assert [line.get_label() for line in _lines(fig, "joint")] == names
    # Limits the motion reaches stay in view, with no note.
    fig = plotting.plot_joints(traj, LIMITS, order=3)
    assert not [t for t in fig.axes[0].texts if t.get_gid() == "limit-note"]


def test_a_prismatic_joint_is_plotted_in_metres(result):
    traj = result.trajectory
    flags = [True] + [False] * (traj.dof - 1)
    fig = plotting.plot_joints(traj, order=1, deg=True, prismatic=flags, dt=0.05)
    first, second = _lines(fig, "joint")[:2]
    t = np.asarray(first.get_xdata())
    np.testing.assert_allclose(first.get_ydata(), traj(t, 1)[:, 0])  # as given, m/s
    np.testing.assert_allclose(second.get_ydata(), np.rad2deg(traj(t, 1)[:, 1]))
    assert "prismatic m/s" in fig.axes[0].get_ylabel()
    with pytest.raises(InvalidInput, match="one flag per joint"):
        plotting.plot_joints(traj, order=1, prismatic=[True])


def test_plot_joints_rejects_bad_input(result):
    with pytest.raises(InvalidInput, match="order"):
        plotting.plot_joints(result.trajectory, order=4)
    wrong = hp.Limits([1.0] * 5, [1.0] * 5, [1.0] * 5)
    with pytest.raises(InvalidInput, match="5 joints"):
        plotting.plot_joints(result.trajectory, wrong, order=1)


def test_plot_front_highlights_selected_and_overlays_fronts(result):
    front = result.front
    extra = front.objectives[::2] * np.array([1.1, 1.0])
    fig = plotting.plot_front(front, result.selected, reference=[(extra, "other run")])
    (selected,) = _lines(fig, "selected")
    assert selected.get_xdata()[0] == front.objectives[result.selected, 0]
    assert selected.get_ydata()[0] == pytest.approx(
        np.rad2deg(front.objectives[result.selected, 1])
    )
    (overlay,) = _lines(fig, "extra-front")
    assert overlay.get_label() == "other run"
    assert len(overlay.get_xdata()) == extra.shape[0]
    assert "deg/s" in fig.axes[0].get_ylabel()

    fig = plotting.plot_front(front, reference=[extra, extra], labels=["a", "b"], deg=False)
    assert [line.get_label() for line in _lines(fig, "extra-front")] == ["a", "b"]
    assert _lines(fig, "selected") == []
    with pytest.raises(InvalidInput, match="labels"):
        plotting.plot_front(front, reference=[extra], labels=["a", "b"])
    with pytest.raises(InvalidInput, match="selected"):
        plotting.plot_front(front, len(front))


def test_plot_front_and_membership_with_infeasible_members(result):
    front = result.front
    violation = front.violation.copy()
    violation[-2:] = 0.5
    membership = front.membership.copy()
    membership[-2:] = np.nan
    mixed = hp.Front(
        front.intervals, front.objectives, violation, membership, front.extrema, front.clearance
    )
    fig = plotting.plot_front(mixed, 0)
    feasible_line, infeasible_marks = _lines(fig, "front")
    assert len(feasible_line.get_xdata()) == len(front) - 2
    assert len(infeasible_marks.get_xdata()) == 2

    fig = plotting.plot_membership(mixed, 0)
    (curve,) = _lines(fig, "membership")
    np.testing.assert_array_equal(curve.get_xdata(), np.arange(len(front)))  # as selected
    np.testing.assert_array_equal(curve.get_ydata(), membership)
    (star,) = _lines(fig, "selected")
    assert star.get_xdata()[0] == 0


def test_plot_relative_gaps_matches_direct_computation(result):
    front = result.front
    fig = plotting.plot_relative_gaps(front)
    (points,) = _lines(fig, "relative-gap")
    # Independent of pareto.relative_gaps: consecutive distances in (s, deg/s^3).
    F = front.objectives[front.violation == 0] * np.array([1.0, 180.0 / np.pi])
    F = F[np.argsort(F[:, 0], kind="stable")]
    d = np.sqrt(np.sum(np.diff(F, axis=0) ** 2, axis=1))
    np.testing.assert_allclose(points.get_ydata(), (d - d.mean()) / d.mean(), atol=1e-12)
    np.testing.assert_array_equal(points.get_xdata(), np.arange(1, d.shape[0] + 1))


def test_plot_history_and_save_figure(result, tmp_path):
    history = result.history
    fig = plotting.plot_history(history)
    assert len(fig.axes) == 3
    for ax in fig.axes:
        (line,) = [ln for ln in ax.lines if ln.get_gid() == "history"]
        assert len(line.get_xdata()) == history.archive_size.shape[0]
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), history.archive_size)
    path = tmp_path / "history.png"
    plotting.save_figure(fig, path)
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    with pytest.raises(InvalidInput, match="Figure"):
        plotting.save_figure("not a figure", tmp_path / "x.png")


def test_paper_obstacle_free_with_shape_prints_both_families(tmp_path, capsys):
    script = load_script("paper_obstacle_free")
    out_dir = tmp_path / "figures"
    args = ["--out", str(out_dir), "--swarm", "20", "--iterations", "5", "--repository", "20"]
    code = script.main([*args, "--refine", "none", "--shape"])
    assert code == 0
    assert (out_dir / "fronts_shape.png").read_bytes()[:8] == PNG_SIGNATURE
    text = capsys.readouterr().out
    found = re.search(r"minimum time: paper family (\S+) s, jerk-step family (\S+) s", text)
    assert found, "no line with both families' minimum times"
    paper_t, shape_t = float(found[1]), float(found[2])
    assert shape_t < paper_t and shape_t <= 7.70  # the physical limit is 7.665 s
    assert "jerk-step" in text.split("#  family", 1)[1]


def test_shape_around_obstacle_clears_the_sphere(tmp_path, capsys):
    script = load_script("shape_around_obstacle")
    code = script.main(["--out", str(tmp_path), "--scene", "mid-segment"])
    assert code == 0
    text = capsys.readouterr().out
    assert "paper family alone: 0 collision-free members" in text
    found = re.search(
        r"certified clearance (\S+) mm \(exact distances at 20,001 samples: "
        r"smallest (\S+) mm\)",
        text,
    )
    assert found
    certified, dense = float(found[1]), float(found[2])
    assert 0.0 <= certified <= dense + 1e-6
    for name in ("3d", "clearance", "front"):
        assert (tmp_path / f"around_mid-segment_{name}.png").read_bytes()[:8] == PNG_SIGNATURE
