"""TrajectoryProblem: the time scale of the limit check and the time-scaled copies."""

from __future__ import annotations

import numpy as np
import pytest

import hybridplan as hp
from hybridplan import paper
from hybridplan.errors import InvalidInput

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
