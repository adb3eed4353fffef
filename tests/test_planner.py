"""plan(): the paper benchmark end to end on reduced settings, determinism, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import hybridplan as hp
from hybridplan import paper
from hybridplan.errors import InvalidInput

VIA = paper.via()
LIMITS = paper.limits()
SMALL = hp.PlannerConfig(swarm=hp.SwarmConfig(size=30, repository=30, iterations=15), seed=3)


@pytest.fixture(scope="module")
def result() -> hp.PlanResult:
    return hp.plan(VIA, limits=LIMITS, config=SMALL)


def test_front_is_feasible_under_an_independent_dense_check(result):
    assert result.success and result.status is hp.PlanStatus.OK
    assert len(result.front) > 5
    assert np.all(result.front.violation == 0)
    bands = [LIMITS.velocity, LIMITS.acceleration, LIMITS.jerk]
    for h in result.front.intervals:
        spline = hp.ViaPointSpline(VIA, h)
        t = np.linspace(0.0, spline.duration, 20001)
        assert np.all(np.abs(spline(t, 0)) <= np.pi + 1e-9)
        for nu, limit in enumerate(bands, start=1):
            assert np.all(np.abs(spline(t, nu)) <= limit * (1 + 1e-9))


def test_selected_trajectory_within_limits_and_consistent(result):
    k = result.selected
    assert result.front.violation[k] == 0
    peak = result.front.extrema.peak[k]
    assert np.all(peak[1] <= LIMITS.velocity + 1e-12)
    assert np.all(peak[2] <= LIMITS.acceleration + 1e-12)
    assert np.all(peak[3] <= LIMITS.jerk + 1e-12)
    traj = result.trajectory
    np.testing.assert_allclose(traj.duration, result.front.objectives[k, 0], rtol=1e-12)
    np.testing.assert_allclose(traj.jerk_objective, result.front.objectives[k, 1], rtol=1e-12)
    np.testing.assert_allclose(traj(traj.via_times), VIA, atol=1e-9)
    # The selection is the feasible member of largest fuzzy membership.
    assert result.front.membership[k] == np.nanmax(result.front.membership) == 1.0


def test_front_is_sorted_non_dominated_and_metrics_consistent(result):
    F = result.front.objectives
    assert np.all(np.diff(F[:, 0]) >= 0)
    assert np.all(np.diff(F[:, 1]) <= 0)  # feasible, non-dominated, sorted by time
    m = result.metrics
    assert m.min_time == F[0, 0] and m.max_time == F[-1, 0]
    assert 0 < m.hypervolume_normalized < 1
    assert m.delta_with_reference is False
    assert result.front.intervals.shape == (len(F), VIA.shape[0] + 1)
    assert np.all(result.front.intervals >= 0.05) and np.all(result.front.intervals <= 5.0)
    assert result.evaluations == 30 * 16
    assert set(result.timings) >= {"swarm", "total"}
    assert result.history.archive_size.shape == (16,)


def test_same_seed_same_answer():
    a = hp.plan(VIA, limits=LIMITS, config=SMALL)
    b = hp.plan(VIA, limits=LIMITS, config=SMALL)
    np.testing.assert_array_equal(a.front.intervals, b.front.intervals)
    assert a.selected == b.selected
    c = hp.plan(VIA, limits=LIMITS, config=hp.PlannerConfig(swarm=SMALL.swarm, seed=4))
    assert not np.array_equal(a.front.intervals[: len(c.front)], c.front.intervals[: len(a.front)])


def test_midpoint_mode_plans_with_n_minus_one_variables():
    config = hp.PlannerConfig(swarm=SMALL.swarm, virtual_points="midpoint")
    r = hp.plan(VIA, limits=LIMITS, config=config)
    assert r.front.intervals.shape[1] == VIA.shape[0] - 1
    assert r.success
    t = r.trajectory.times
    np.testing.assert_allclose(t[1], 0.5 * r.trajectory.via_times[1])


def test_impossible_limits_report_failure_with_the_least_violating_member():
    tight = hp.Limits(LIMITS.velocity * 0.01, LIMITS.acceleration, LIMITS.jerk, np.pi)
    r = hp.plan(VIA, limits=tight, config=SMALL)
    assert not r.success and r.status is hp.PlanStatus.INFEASIBLE  # limits, not obstacles
    assert "no feasible" in r.message
    assert r.front.violation[r.selected] == r.front.violation.min() > 0


def test_impossible_limits_fail_fast_and_advise_longer_intervals():
    tight = hp.Limits(LIMITS.velocity * 0.01, LIMITS.acceleration, LIMITS.jerk, np.pi)
    r = hp.plan(VIA, limits=tight, config=SMALL)
    d = r.diagnosis
    assert d is not None and d.gave_up and d.iterations == SMALL.swarm.give_up_iteration
    assert r.evaluations == SMALL.swarm.size * (d.iterations + 1)
    assert d.link is None and hp.Advice.WIDER_INTERVAL_BOUNDS in d.advice
    assert "stopped after 5 of 15 iterations" in r.message  # 20 %, but at least 5


def test_a_blocked_path_fails_fast_and_names_what_is_in_the_way():
    via, obstacles = paper.blocked_scene("mid-segment")
    r = hp.plan(via, obstacles, limits=LIMITS, config=SMALL)
    assert r.status is hp.PlanStatus.COLLIDING
    d = r.diagnosis
    assert d.gave_up and r.history.archive_size.size == d.iterations + 1 == 6
    # Where the least violating member comes closest, found again independently: dense
    # samples of its motion, every link against the one obstacle.
    member = r.member(r.selected)
    t = np.linspace(0.0, member.duration, 4001)
    found = r.problem.collision.distances(member(t))
    k = int(np.argmin(found.distance))
    assert abs(t[k] - d.time) < 0.05 * member.duration
    assert d.link == r.problem.collision.links[int(found.link[k])].name and d.obstacle == 0
    assert d.nearest_via == int(np.argmin(np.abs(member.via_times - d.time)))
    assert d.clearance == r.clearance < 0
    assert d.advice[0] is hp.Advice.SHAPE_FREEDOM and hp.Advice.MOVE_VIA_POINT in d.advice
    assert f"link {d.link!r} to obstacle 0" in r.message
    # Asked to run the whole budget, it does; a solvable plan has no diagnosis.
    whole = dataclasses.replace(SMALL, swarm=dataclasses.replace(SMALL.swarm, give_up=1.0))
    assert not hp.plan(via, obstacles, limits=LIMITS, config=whole).diagnosis.gave_up
    assert hp.plan(VIA, limits=LIMITS, config=SMALL).diagnosis is None


def test_the_result_keeps_its_inputs_and_rebuilds_any_member(result):
    inputs = result.inputs
    np.testing.assert_array_equal(inputs.via, VIA)
    assert inputs.limits is LIMITS and not inputs.position_from_robot
    assert inputs.robot_name == "puma560" and inputs.joint_names == hp.puma560().joint_names
    assert inputs.obstacles == () and [b.name for b in inputs.links] == [
        "shoulder",
        "upper_arm",
        "forearm",
        "wrist",
    ]
    assert result.config is SMALL and result.seed == SMALL.seed
    for i in (0, len(result.front) // 2, -1):
        # An independent rebuild from the via-points and the member's intervals.
        expected = hp.ViaPointSpline(VIA, result.front.intervals[i])
        member = result.member(i)
        t = np.linspace(0.0, expected.duration, 501)
        for nu in range(4):
            np.testing.assert_array_equal(member(t, nu), expected(t, nu))
    np.testing.assert_array_equal(result.member(result.selected).coeffs, result.trajectory.coeffs)
    again = result.evaluate()
    np.testing.assert_array_equal(again.objectives, result.front.objectives)
    np.testing.assert_array_equal(again.violation, result.front.violation)
    np.testing.assert_array_equal(
        result.evaluate([2, 0]).objectives, result.front.objectives[[2, 0]]
    )
    for bad in (len(result.front), -len(result.front) - 1, 1.5, True):
        with pytest.raises(InvalidInput, match="member index"):
            result.member(bad)


def test_limits_without_position_record_the_robots():
    no_position = hp.Limits(LIMITS.velocity, LIMITS.acceleration, LIMITS.jerk)
    inside = np.deg2rad([[0, 0, 0, 0, 0, 0], [30, 20, -40, 10, 20, 30]])
    tiny = hp.PlannerConfig(swarm=hp.SwarmConfig(size=8, iterations=2, repository=8))
    r = hp.plan(inside, limits=no_position, config=tiny)
    assert r.inputs.position_from_robot
    np.testing.assert_array_equal(r.inputs.limits.position, hp.puma560().position_limits)
    assert no_position.position is None  # the caller's limits are left as they were


def test_obstacles_need_a_robot_that_carries_link_boxes():
    bare = hp.puma560().with_links(())
    sphere = hp.Sphere(0.05, [2.0, 2.0, 2.0])
    with pytest.raises(InvalidInput, match=r"carries no link boxes.*with_links"):
        hp.plan(VIA, [sphere], limits=LIMITS, robot=bare, config=SMALL)
    assert hp.plan(VIA, limits=LIMITS, robot=bare, config=SMALL).success  # free space: fine


def test_position_defaults_to_the_robot_joint_limits():
    # Via-point 2 has joint 3 at 100 deg, outside the PUMA560's [-225, 45] deg.
    no_position = hp.Limits(LIMITS.velocity, LIMITS.acceleration, LIMITS.jerk)
    with pytest.raises(InvalidInput, match=r"via\[1, 2\].*joint 2"):
        hp.plan(VIA, limits=no_position, config=SMALL)


@pytest.mark.parametrize(
    ("via", "pattern"),
    [
        (VIA[:, :5], r"shape \(4, 5\).*6 joints"),
        (VIA[:1], r"at least 2 via-points"),
        (np.where(np.eye(4, 6, dtype=bool), np.nan, VIA), r"via must be finite"),
        (VIA.ravel(), r"shape \(24,\)"),
    ],
)
def test_bad_via_points_are_rejected_with_a_clear_message(via, pattern):
    with pytest.raises(InvalidInput, match=pattern):
        hp.plan(via, limits=LIMITS, config=SMALL)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"robot": "puma560"}, r"robot must be a hybridplan\.Robot, got str"),
        ({"callback": 1}, r"callback must be a callable \(or None\), got int"),
        ({"refine_callback": "print"}, r"refine_callback must be a callable"),
        ({"via": VIA + 1e-3j}, r"via must be real numbers, got complex numbers"),
        ({"via": VIA > 0}, r"via must be real numbers, got booleans"),
        ({"via": VIA.astype(str)}, r"via must be real numbers, got text"),
        ({"limits": {"velocity": 1.0}}, r"limits must be a hybridplan\.Limits, got dict"),
        ({"boundary": 0.0}, r"boundary must be a hybridplan\.BoundaryConditions, got float"),
        ({"config": "fast"}, r"config must be a PlannerConfig, got str"),
    ],
)
def test_wrong_arguments_are_refused_before_planning(kwargs, pattern):
    arguments = {"via": VIA, "limits": LIMITS, "config": SMALL, **kwargs}
    with pytest.raises(InvalidInput, match=pattern):
        hp.plan(**arguments)


def test_a_swarm_batch_too_large_for_memory_is_refused_before_planning():
    via = np.zeros((3000, 6))
    via[:, 0] = np.linspace(0.0, 1.0, 3000)
    # Each candidate's spline through 3000 via-points has 3001 spans of 36 Taylor coefficients
    # (0.86 MB, with the control points and knots 1.1 MB), and its evaluation holds about twice
    # that: over 10 GB for 5000 candidates, more than the 4 GiB allowed.
    config = hp.PlannerConfig(swarm=hp.SwarmConfig(size=5000))
    with pytest.raises(InvalidInput, match=r"swarm of 5000 candidates through 3000 via-points"):
        hp.plan(via, limits=LIMITS, config=config)


def test_bad_limits_are_rejected():
    with pytest.raises(InvalidInput, match=r"limits.velocity.*strictly positive"):
        hp.Limits([1, 1, -1, 1, 1, 1], [1] * 6, [1] * 6)
    with pytest.raises(InvalidInput, match=r"limits.jerk must have shape \(6,\)"):
        hp.Limits([1] * 6, [1] * 6, [1] * 5)
    with pytest.raises(InvalidInput, match=r"limits.acceleration must be finite"):
        hp.Limits([1] * 6, [1, np.inf, 1, 1, 1, 1], [1] * 6)
    with pytest.raises(InvalidInput, match=r"lower < upper"):
        hp.Limits([1] * 2, [1] * 2, [1] * 2, position=[[0, 1], [1, 0]])
    with pytest.raises(InvalidInput, match=r"limits are given for 3 joints"):
        hp.TrajectoryProblem(VIA, hp.Limits([1] * 3, [1] * 3, [1] * 3, [4] * 3))


@pytest.mark.parametrize(
    "bounds", [(0.0, 5.0), (-1.0, 5.0), (5.0, 5.0), (6.0, 5.0), (0.1, np.nan), (1.0,)]
)
def test_bad_interval_bounds_are_rejected(bounds):
    with pytest.raises(InvalidInput, match="interval_bounds"):
        hp.PlannerConfig(interval_bounds=bounds)


def test_non_obstacles_and_bad_refinement_are_refused_not_ignored():
    with pytest.raises(InvalidInput, match=r"obstacles\[0\]"):
        hp.plan(VIA, [object()], limits=LIMITS, config=SMALL)
    with pytest.raises(InvalidInput, match="refine"):
        hp.PlannerConfig(refine="everything")


def test_callback_sees_every_iteration():
    seen = []
    hp.plan(VIA, limits=LIMITS, config=SMALL, callback=seen.append)
    assert [s.iteration for s in seen] == list(range(16))
    assert all(s.iterations == 15 for s in seen)
