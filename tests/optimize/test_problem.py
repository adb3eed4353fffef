"""TrajectoryProblem: the time scale of the limit check and the time-scaled copies."""

from __future__ import annotations

import numpy as np
import pytest

import hybridplan as hp
from hybridplan import paper
from hybridplan.errors import InvalidInput
from hybridplan.optimize.pareto import Rivals, dominance_matrix, dominates_pairwise
from hybridplan.robot import puma560_link_boxes

VIA = paper.via()
LIMITS = paper.limits()


def dense_usage(h: np.ndarray) -> float:
    """Largest |derivative| / limit over velocity, acceleration and jerk, densely sampled."""
    spline = hp.ViaPointSpline(VIA, h)
    t = np.linspace(0.0, spline.duration, 40001)
    limits = (LIMITS.velocity, LIMITS.acceleration, LIMITS.jerk)
    return max(float(np.max(np.abs(spline(t, nu)) / lim)) for nu, lim in enumerate(limits, 1))


def test_time_scale_puts_the_trajectory_on_its_limit_boundary():
    problem = hp.TrajectoryProblem(VIA, LIMITS, (0.05, 50.0))
    rng = np.random.default_rng(0)
    X = rng.uniform(1.0, 3.0, size=(12, 5))
    scale = problem.evaluate(X).time_scale
    assert np.all(np.isfinite(scale))
    for h, c in zip(X, scale):
        usage = dense_usage(h * c)
        assert 1.0 - 1e-4 <= usage <= 1.0 + 1e-12  # sampling can only miss a little of the peak
        # Slower than c is feasible, faster is not: c is the smallest feasible factor.
        assert problem.evaluate((h * c * 1.001)[None]).violation[0] == 0.0
        assert problem.evaluate((h * c * 0.999)[None]).violation[0] > 0.0


def test_time_scaled_copies_are_feasible_and_follow_the_scaling_law():
    problem = hp.TrajectoryProblem(VIA, LIMITS, (0.05, 5.0))
    rng = np.random.default_rng(1)
    X = rng.uniform(0.5, 3.0, size=(40, 5))
    ev = problem.evaluate(X)
    Xs, Fs, CVs = problem.time_scaled_copies(X, ev)
    assert 0 < Xs.shape[0] <= 40
    assert np.all(CVs == 0)
    assert np.all((Xs >= 0.05) & (Xs <= 5.0))
    again = problem.evaluate(Xs)
    assert np.all(again.violation == 0)
    np.testing.assert_allclose(again.objectives, Fs, rtol=1e-9)


def test_position_violations_have_no_time_scale():
    problem = hp.TrajectoryProblem(VIA, LIMITS)
    # A short first and a long second interval make joint 3 overshoot 180 deg (dense check).
    h = np.array([0.1, 5.0, 1.0, 1.0, 1.0])
    spline = hp.ViaPointSpline(VIA, h)
    assert np.abs(spline(np.linspace(0, spline.duration, 10001))[:, 2]).max() > np.pi
    ev = problem.evaluate(h[None])
    assert ev.excess[0, 0, 2] > 0
    assert np.isinf(ev.time_scale[0])
    Xs, _, _ = problem.time_scaled_copies(h[None], ev)
    assert Xs.shape[0] == 0


def test_problem_rejects_bad_bounds_and_modes():
    with pytest.raises(InvalidInput, match=r"0 < low < high"):
        hp.TrajectoryProblem(VIA, LIMITS, (1.0, 0.5))
    with pytest.raises(InvalidInput, match=r"virtual_points"):
        hp.TrajectoryProblem(VIA, LIMITS, virtual_points="middle")
    with pytest.raises(InvalidInput, match=r"X must have shape \(any, 5\)"):
        hp.TrajectoryProblem(VIA, LIMITS).evaluate(np.ones((3, 4)))


@pytest.mark.parametrize(
    ("ends", "pattern"),
    [
        ({"end_velocity": [1e300] * 6}, r"boundary\.end_velocity of joint 0 is 1e\+300"),
        ({"start_jerk": [0, 0, 0, 0, 0, -2.0]}, r"boundary\.start_jerk of joint 5 is -2"),
    ],
)
def test_end_conditions_beyond_the_limits_are_refused(ends, pattern):
    limits = paper.limits()
    with pytest.raises(InvalidInput, match=pattern):
        hp.TrajectoryProblem(paper.via(), limits, boundary=hp.BoundaryConditions(**ends))
    inside = {k: np.sign(v) * 0.5 * limits.jerk[0] for k, v in ends.items()}
    hp.TrajectoryProblem(paper.via(), limits, boundary=hp.BoundaryConditions(**inside))


def scene_c_problem() -> hp.TrajectoryProblem:
    via, obstacles = paper.obstacle_scene("c")
    robot = hp.puma560()
    checker = hp.CollisionChecker(robot, obstacles, puma560_link_boxes(), 0.02)
    return hp.TrajectoryProblem(via, LIMITS, paper.INTERVAL_BOUNDS, collision=checker)


def test_candidates_beaten_whatever_their_clearance_skip_the_certificate():
    problem = scene_c_problem()
    rng = np.random.default_rng(4)
    X = rng.uniform(0.8, 3.0, size=(60, problem.n_var))
    full = problem.evaluate(X)
    limits_part = full.excess.sum(axis=(1, 2))
    assert 0 < np.sum(limits_part > 0) < 60
    # Rivals: personal bests that are feasible and faster and smoother than half of the
    # candidates, infeasible (violation 0.5) for the others; one repository member dominating
    # every candidate's objectives and one dominating nothing.
    half = np.arange(60) % 2 == 0
    personal_F = np.where(half[:, None], 0.5 * full.objectives, 2.0 * full.objectives)
    personal_CV = np.where(half, 0.0, 0.5)
    best = full.objectives.min(axis=0)
    repository_F = np.array([0.5 * best, [1e9, 1e9]])
    lazy = problem.evaluate(X, Rivals(personal_F, personal_CV, repository_F, np.zeros(2)))
    skipped = ~lazy.certified
    assert skipped.any() and lazy.certified.any()
    # Only candidates that leave their limits are skipped; the others are evaluated exactly.
    assert np.all(limits_part[skipped] > 0)
    for name in ("objectives", "excess", "time_scale", "time_scale_error"):
        assert np.array_equal(getattr(lazy, name), getattr(full, name)), name
    for name in ("violation", "clearance", "collision"):
        assert np.array_equal(getattr(lazy, name)[~skipped], getattr(full, name)[~skipped]), name
    assert np.all(np.isnan(lazy.clearance[skipped]))
    assert np.array_equal(lazy.violation[skipped], limits_part[skipped])
    # With their true violation, every skipped candidate loses to its personal best and to the
    # repository, and so does its time-scaled copy: the swarm decides the same.
    assert np.all(
        dominates_pairwise(
            personal_F[skipped],
            personal_CV[skipped],
            full.objectives[skipped],
            full.violation[skipped],
        )
    )
    pool_F = np.vstack([repository_F, full.objectives[skipped]])
    D = dominance_matrix(pool_F, np.append(np.zeros(2), full.violation[skipped]))
    assert np.all(D[:2, 2:].any(axis=0))
    # Which candidate with a personal best of violation 0.5 can be skipped depends on its limits.
    odd = skipped & ~half
    assert np.all(limits_part[odd] > 0.5)
    with pytest.raises(InvalidInput, match="one personal best per candidate"):
        problem.evaluate(X[:5], Rivals(personal_F, personal_CV, repository_F, np.zeros(2)))
    copies = problem.time_scaled_copies(X, lazy)
    true_copies = problem.time_scaled_copies(X, full)
    assert copies[0].shape[0] == true_copies[0].shape[0] - np.sum(
        skipped & np.isin(np.arange(60), _copied(problem, X, full))
    )


def _copied(problem: hp.TrajectoryProblem, X: np.ndarray, ev: hp.Evaluation) -> np.ndarray:
    """Indices of the candidates that have a time-scaled copy."""
    scaled = X * ev.safe_time_scale[:, None]
    ok = np.isfinite(ev.safe_time_scale)
    ok &= np.all((scaled >= problem.lower) & (scaled <= problem.upper), axis=1)
    return np.flatnonzero(ok)


def test_the_swarm_decides_the_same_without_the_skipped_certificates():
    via, obstacles = paper.obstacle_scene("c")
    config = hp.PlannerConfig(seed=2, swarm=hp.SwarmConfig(size=30, repository=30, iterations=8))
    skipped = []
    evaluate = hp.TrajectoryProblem.evaluate

    def counting(self, X, rivals=None):
        ev = evaluate(self, X, rivals)
        skipped.append(int(np.sum(~ev.certified)))
        return ev

    def blind(self, X, rivals=None):
        return evaluate(self, X)  # every candidate certified

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(hp.TrajectoryProblem, "evaluate", counting)
        lazy = hp.plan(via, obstacles, limits=LIMITS, config=config)
        mp.setattr(hp.TrajectoryProblem, "evaluate", blind)
        every = hp.plan(via, obstacles, limits=LIMITS, config=config)
    assert sum(skipped) > 0
    for name in ("intervals", "objectives", "violation", "clearance"):
        assert np.array_equal(getattr(lazy.front, name), getattr(every.front, name)), name
    assert np.array_equal(lazy.history.feasible_fraction, every.history.feasible_fraction)
    assert np.array_equal(lazy.history.hypervolume, every.history.hypervolume)
