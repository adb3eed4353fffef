"""Shape freedom: the jerk-step family, its NLP, the yardstick and the front of both families.

Every check is against an independent computation: closed-form motions, the classical
rest-to-rest time of a jerk-limited move, dense sampling, exact distances at dense samples.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import hybridplan as hp
from hybridplan import paper
from hybridplan.config import ShapeConfig
from hybridplan.errors import InvalidInput
from hybridplan.io import export
from hybridplan.optimize.shape.front import segment_steps
from hybridplan.optimize.shape.program import END_FRACTION, Objective, StepProgram, segment_grid
from hybridplan.trajectory.limits import extrema

VIA = paper.via()
LIMITS = paper.limits()
SMALL = hp.SwarmConfig(size=30, repository=30, iterations=10)


def constant_jerk(jerk: float, duration: float, steps: int) -> hp.JerkStepTrajectory:
    """One joint from rest under a constant jerk, cut into ``steps`` equal steps, its node states
    in closed form (q = j t^3 / 6, v = j t^2 / 2, a = j t)."""
    t = np.linspace(0.0, duration, steps + 1)
    q, v, a = jerk * t**3 / 6, jerk * t**2 / 2, jerk * t
    return hp.JerkStepTrajectory(
        t, q[:, None], v[:, None], a[:, None], np.full((steps, 1), jerk), np.array([0, steps])
    )


def rest_to_rest_time(distance: float, v: float, a: float, j: float) -> float:
    """The classical minimum time of a rest-to-rest move with jerk, acceleration and velocity
    limits, when both the acceleration and the velocity limit are reached
    (``v >= a^2 / j`` and ``distance >= v (v / a + a / j)``): ``D / v + v / a + a / j``."""
    assert v >= a * a / j and distance >= v * (v / a + a / j)
    return distance / v + v / a + a / j


def dense_violation(member, via, limits: hp.Limits, samples: int = 100_001) -> dict[str, float]:
    """Via-point error at the via times, the largest limit usage over ``samples`` times, and the
    end velocity, acceleration and jerk, all from evaluating the member."""
    t = np.linspace(0.0, member.duration, samples)
    usage = max(
        float((np.abs(member(t, nu)) / limit).max())
        for nu, limit in enumerate((limits.velocity, limits.acceleration, limits.jerk), start=1)
    )
    ends = max(
        float(np.abs(member(np.array([0.0, member.duration]), nu)).max()) for nu in (1, 2, 3)
    )
    return {
        "via": float(np.abs(member(member.via_times, 0) - via).max()),
        "usage": usage,
        "ends": ends,
    }


# --- the jerk-step family ----------------------------------------------------------------------


def test_jerk_step_trajectory_matches_the_closed_form_motion():
    motion = constant_jerk(0.3, 2.0, 7)
    t = np.linspace(0.0, 2.0, 1001)
    np.testing.assert_allclose(motion(t, 0)[:, 0], 0.3 * t**3 / 6, atol=1e-15)
    np.testing.assert_allclose(motion(t, 1)[:, 0], 0.3 * t**2 / 2, atol=1e-15)
    np.testing.assert_allclose(motion(t, 2)[:, 0], 0.3 * t, atol=1e-15)
    np.testing.assert_allclose(motion(t, 3)[:, 0], 0.3, atol=1e-15)
    assert motion.continuity_error < 1e-15
    # int j^2 dt / T = j^2: the RMS jerk of a constant jerk is its modulus.
    assert motion.jerk_objective == pytest.approx(0.3, rel=1e-14)


def test_jerk_step_coefficients_give_the_dense_extrema():
    rng = np.random.default_rng(4)
    steps = 9
    jerk = rng.uniform(-1, 1, (steps, 2))
    dt = rng.uniform(0.1, 0.4, steps)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    q, v, a = [np.zeros(2)], [np.zeros(2)], [np.zeros(2)]
    for k in range(steps):  # exact integration, step by step
        h, j = dt[k], jerk[k]
        q.append(q[-1] + h * v[-1] + h**2 * a[-1] / 2 + h**3 * j / 6)
        v.append(v[-1] + h * a[-1] + h**2 * j / 2)
        a.append(a[-1] + h * j)
    motion = hp.JerkStepTrajectory(
        t, np.array(q), np.array(v), np.array(a), jerk, np.array([0, steps])
    )
    found = extrema(motion.coeffs[None], motion.spans[None])
    # The nodes too: acceleration has its kinks there (the jerk jumps), so its extremes may sit
    # exactly on a node.
    ts = np.union1d(np.linspace(0.0, t[-1], 200_001), t)
    for nu in range(4):
        values = motion(ts, nu)
        np.testing.assert_allclose(found.maximum[0, nu], values.max(axis=0), atol=1e-9)
        np.testing.assert_allclose(found.minimum[0, nu], values.min(axis=0), atol=1e-9)


def test_scaling_keeps_the_path_and_divides_each_derivative():
    motion = constant_jerk(0.5, 1.0, 4)
    slow = motion.scaled(2.0)
    t = np.linspace(0.0, 1.0, 51)
    np.testing.assert_allclose(slow(2.0 * t, 0), motion(t, 0), atol=1e-15)
    for nu in (1, 2, 3):
        np.testing.assert_allclose(slow(2.0 * t, nu), motion(t, nu) / 2.0**nu, atol=1e-15)


def test_jerk_step_trajectory_refuses_bad_nodes_and_times():
    with pytest.raises(InvalidInput, match="increasing node times"):
        hp.JerkStepTrajectory(
            np.array([0.0, 1.0, 1.0]),
            np.zeros((3, 1)),
            np.zeros((3, 1)),
            np.zeros((3, 1)),
            np.zeros((2, 1)),
            np.array([0, 2]),
        )
    motion = constant_jerk(1.0, 1.0, 2)
    with pytest.raises(InvalidInput, match=r"t must lie in \[0, 1.0\]"):
        motion(1.5)
    with pytest.raises(InvalidInput, match="nu must be"):
        motion(0.5, 4)


def test_segment_steps_and_grid():
    counts = segment_steps(np.array([1.0, 2.0, 3.0, 0.5]), 40)
    assert counts.sum() == 40 and counts[0] >= 3 and counts[-1] >= 3 and np.all(counts >= 1)
    assert counts[2] > counts[1] > counts[3] - 3  # in proportion to the durations
    with pytest.raises(InvalidInput, match="too few"):
        segment_steps(np.ones(5), 8)
    grid = segment_grid(np.array([4, 5, 6]), end_steps=True)
    for w in grid:
        assert w.sum() == pytest.approx(1.0, abs=1e-15)
    assert grid[0][0] == END_FRACTION and grid[-1][-1] == END_FRACTION


# --- the NLP and the yardstick against the closed form --------------------------------------


def test_yardstick_reaches_the_classical_rest_to_rest_time():
    limits = hp.Limits(velocity=[1.0], acceleration=[2.0], jerk=[8.0])
    via = np.array([[0.0], [3.0]])
    exact = rest_to_rest_time(3.0, 1.0, 2.0, 8.0)  # 3 + 0.5 + 0.25
    found = hp.jerk_limited_min_time(via, limits, steps=400)
    assert exact <= found.duration <= exact * 1.002
    motion = found.trajectory
    check = dense_violation(motion, via, limits)
    assert check["via"] <= 1e-9 and check["usage"] <= 1 + 1e-9


def test_step_program_minimum_time_with_zero_end_jerk_is_close_to_the_classical_time():
    limits = hp.Limits(velocity=[1.0], acceleration=[2.0], jerk=[8.0])
    via = np.array([[0.0], [3.0]])
    exact = rest_to_rest_time(3.0, 1.0, 2.0, 8.0)
    start = hp.ViaPointSpline(via, [1.0, 4.0, 1.0])
    program = StepProgram(via, limits, hp.BoundaryConditions(), np.array([120]))
    out = program.solve(program.start(start), Objective.TIME)
    assert out.feasible and out.trajectory is not None
    # The end steps hold zero jerk for END_FRACTION of the motion each: at most that much slower.
    assert exact <= out.trajectory.duration <= exact * (1 + 2 * END_FRACTION + 2e-3)
    check = dense_violation(out.trajectory, via, limits)
    assert check["via"] <= 1e-9 and check["usage"] <= 1 + 1e-9 and check["ends"] <= 1e-9


# --- plans with shape freedom ------------------------------------------------------------------


@pytest.fixture(scope="module")
def shaped() -> hp.PlanResult:
    config = hp.PlannerConfig(
        swarm=SMALL, interval_bounds=paper.INTERVAL_BOUNDS, shape=ShapeConfig(points=6)
    )
    return hp.plan(VIA, limits=LIMITS, config=config)


def test_every_member_of_both_families_passes_a_dense_check(shaped):
    shape = shaped.shape
    assert shape is not None and shaped.status is hp.PlanStatus.OK
    assert np.all(shape.violation == 0)
    assert hp.Family.JERK_STEP in shape.family
    for member in shape.members:
        check = dense_violation(member, VIA, LIMITS)
        assert check["via"] <= 1e-9, check
        assert check["usage"] <= 1 + 1e-9, check
        assert check["ends"] <= 1e-9, check


def test_shape_front_is_faster_and_dominates_the_paper_front(shaped):
    shape = shaped.shape
    # The physical limit is 7.665 s (benchmarks/bench_shape.py); the paper family's 8.4932 s.
    assert shape.min_time <= 7.70
    assert shape.min_time < shape.paper_min_time
    assert shape.hypervolume > shaped.metrics.hypervolume
    F = shape.objectives
    assert np.all(np.diff(F[:, 0]) >= 0) and np.all(np.diff(F[:, 1]) <= 0)
    # Every paper member is weakly dominated by a member of the front of both families.
    for f in shaped.front.objectives[shaped.front.violation == 0]:
        assert np.any(np.all(F <= f * (1 + 1e-12), axis=1))
    # The selection is the member the plan returns.
    assert shaped.trajectory is shape.members[shape.selected]


def test_shape_objectives_are_recomputed_from_the_members(shaped):
    for member, (T, S2) in zip(shaped.shape.members, shaped.shape.objectives):
        t = np.linspace(0.0, member.duration, 400_001)
        jerk = member(t, 3)
        # Trapezoid of jerk^2 over a fine grid (jerk jumps at nodes cost O(dt)).
        rms = np.sqrt(np.trapezoid(jerk**2, t, axis=0) / member.duration)
        assert T == member.duration
        assert S2 == pytest.approx(rms.sum(), rel=1e-4)


def test_same_seed_same_shape_front(shaped):
    again = hp.plan(VIA, limits=LIMITS, config=shaped.config)
    np.testing.assert_array_equal(again.shape.objectives, shaped.shape.objectives)


def test_shape_off_returns_no_shape_front():
    result = hp.plan(VIA, limits=LIMITS, config=hp.PlannerConfig(swarm=SMALL))
    assert result.shape is None and isinstance(result.trajectory, hp.ViaPointSpline)


def test_result_json_rebuilds_every_member(shaped, tmp_path):
    path = export.write_result_json(tmp_path / "result.json", shaped)
    data = json.loads(path.read_text())
    assert data["trajectory"]["family"] == shaped.shape.family[shaped.shape.selected].value
    assert len(data["shape"]["members"]) == len(shaped.shape)
    t = None
    for stored, member in zip(data["shape"]["members"], shaped.shape.members):
        rebuilt = export.trajectory_from_dict(stored)
        t = np.linspace(0.0, member.duration, 101)
        np.testing.assert_array_equal(rebuilt(t, 0), member(t, 0))
    assert t is not None
    rows = export.joint_trajectory(shaped.trajectory, [f"j{i}" for i in range(6)], dt=0.1)
    assert rows["points"][-1]["positions"] == pytest.approx(VIA[-1].tolist(), abs=1e-9)


def test_tolerance_passes_each_intermediate_via_point_within_its_box():
    tol = np.deg2rad(2.0)
    config = hp.PlannerConfig(
        swarm=SMALL,
        interval_bounds=paper.INTERVAL_BOUNDS,
        shape=ShapeConfig(points=0, tolerance=tol),
    )
    loose = hp.plan(VIA, limits=LIMITS, config=config)
    members = [m for m, f in zip(loose.shape.members, loose.shape.family) if f.value != "paper"]
    assert members
    for member in members:
        at = member(member.via_times, 0)
        assert np.abs(at - VIA).max() <= tol + 1e-9
        np.testing.assert_allclose(at[[0, -1]], VIA[[0, -1]], atol=1e-9)  # ends exact
    # A box gives room: the fastest motion is faster than with exact via-points.
    assert loose.shape.min_time < 7.70


def test_shape_config_refuses_bad_values():
    with pytest.raises(InvalidInput, match="shape steps"):
        ShapeConfig(steps=2)
    with pytest.raises(InvalidInput, match="shape tolerance"):
        ShapeConfig(tolerance=-1.0)
    with pytest.raises(InvalidInput, match="shape tolerance"):
        ShapeConfig(tolerance="wide")
    with pytest.raises(InvalidInput, match=r"2 numbers \(one per intermediate via-point\)"):
        ShapeConfig(tolerance=[0.1, 0.2, 0.3]).tolerance_box(4, 6)
    with pytest.raises(InvalidInput, match="ShapeConfig"):
        hp.PlannerConfig(shape={"steps": 10})
    assert ShapeConfig(tolerance=[0.1, 0.2]) == ShapeConfig(tolerance=(0.1, 0.2))


def test_scenario_reads_planner_shape_in_its_units():
    data = paper_scenario_text()
    data["planner"]["shape"] = {"steps": 40, "points": 3, "tolerance": 2}
    scenario = hp.parse_scenario(data)
    shape = scenario.config.shape
    assert shape is not None and shape.steps == 40 and shape.points == 3
    np.testing.assert_allclose(shape.tolerance_box(4, 6)[1:-1], np.deg2rad(2.0))
    assert np.all(shape.tolerance_box(4, 6)[[0, -1]] == 0)


def paper_scenario_text() -> dict:
    import tomllib

    from conftest import ROOT

    return tomllib.loads((ROOT / "examples" / "scenarios" / "paper.toml").read_text())


# --- obstacles on the path ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def blocked() -> hp.PlanResult:
    via, obstacles = paper.blocked_scene("near-via")
    config = hp.PlannerConfig(
        swarm=SMALL, interval_bounds=paper.INTERVAL_BOUNDS, shape=ShapeConfig(points=3)
    )
    return hp.plan(via, obstacles, limits=LIMITS, config=config)


def test_the_paper_family_alone_finds_nothing_on_the_blocked_path(blocked):
    assert not np.any(blocked.front.violation == 0)
    assert np.isnan(blocked.shape.paper_min_time)


def test_blocked_path_front_is_certified_and_the_certificate_is_tight(blocked):
    shape = blocked.shape
    assert blocked.status is hp.PlanStatus.OK and np.any(shape.violation == 0)
    checker = blocked.problem.collision
    for member, certified in zip(shape.members, shape.clearance):
        t = np.linspace(0.0, member.duration, 20_001)
        d = checker.distances(member(t, 0)).distance
        i = int(np.argmin(d))
        near = np.linspace(t[max(i - 1, 0)], t[min(i + 1, t.size - 1)], 2001)
        true = min(float(d.min()), float(checker.distances(member(near, 0)).distance.min()))
        assert certified >= 0.0
        assert certified <= true + 1e-9  # a lower bound
        if true < 0.01:
            assert true - certified <= 0.001  # within 1 mm where it matters
        check = dense_violation(member, paper.via(), LIMITS, 20_001)
        assert check["via"] <= 1e-9 and check["usage"] <= 1 + 1e-9
