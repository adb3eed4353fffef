"""Tests of the Ipopt refinement (hybridplan.refine) and its distance callback
(hybridplan.distance).

Every expectation comes from an independent computation: scipy's BSpline sampled densely against
the limits, Simpson's rule for the jerk objective, SLSQP on sampled limits for the minimum time,
perturbations of the exactly time-scaled duration, central differences of coal distances, coal
distances at sampled configurations, pairwise dominance and a hypervolume sweep written here,
and bounded Brent maximisation of numpy polynomials for the critical points.
"""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np
import pytest
from conftest import PAPER_SEED, PAPER_SWARM
from scipy import optimize
from scipy.integrate import simpson

import hybridplan as hp
from hybridplan import paper
from hybridplan.collision.gradients import DistanceCallback, pair_distance_gradient
from hybridplan.collision.shapes import Cylinder
from hybridplan.config import RefineConfig
from hybridplan.errors import InvalidInput
from hybridplan.optimize.problem import TrajectoryProblem
from hybridplan.optimize.refine import Refiner, reference_front, travel_start
from hybridplan.optimize.refine.exchange import ExchangeLoop
from hybridplan.optimize.refine.nlp import SQP_STALLED, RoundSolver, _sqp_options
from hybridplan.robot import puma560_link_boxes
from hybridplan.trajectory.limits import critical_points
from hybridplan.trajectory.spline import build_batch

VIA = paper.via()
LIMITS = paper.limits()
BOUNDS = paper.INTERVAL_BOUNDS
PROBLEM = TrajectoryProblem(VIA, LIMITS, BOUNDS)
SMALL, SEED = PAPER_SWARM, PAPER_SEED  # the shared plans' settings (conftest)
# |q| <= 180 deg, then velocity, acceleration and jerk: (4, dof), all symmetric.
BANDS = np.stack([LIMITS.position[:, 1], LIMITS.velocity, LIMITS.acceleration, LIMITS.jerk])
SAMPLES_PER_SPAN = 4000  # 20,000 samples over the benchmark's five spans
LIMIT_RTOL = 1e-9
MARGIN = 0.01  # m
# The PUMA560's link boxes lie within this distance (m) of every joint axis that moves them.
REACH = 1.2


def test_paper_position_limits_are_symmetric():
    # BANDS relies on it.
    np.testing.assert_array_equal(-LIMITS.position[:, 0], LIMITS.position[:, 1])


# ----------------------------------------------------------------------------------------------
# independent references
# ----------------------------------------------------------------------------------------------


def knot_times(h: np.ndarray) -> np.ndarray:
    """Span ends (s) of a free-mode decision vector: its intervals are the spans."""
    return np.concatenate([[0.0], np.cumsum(h)])


def dense_times(h: np.ndarray, per_span: int = SAMPLES_PER_SPAN) -> np.ndarray:
    """Samples on every span, both ends included: the jerk peaks at knots, where samples
    between them would miss it by the snap times the step."""
    edges = knot_times(h)
    t = np.concatenate([np.linspace(a, b, per_span) for a, b in zip(edges[:-1], edges[1:])])
    return np.clip(t, 0.0, edges[-1])


def dense_ratios(problem: TrajectoryProblem, h: np.ndarray) -> np.ndarray:
    """``(4, dof)`` largest sampled ``|derivative| / limit`` of scipy's BSpline."""
    spline = problem.spline(h)
    t = dense_times(h)
    return np.stack([np.abs(spline(t, nu)).max(axis=0) / BANDS[nu] for nu in range(4)])


def assert_dense_feasible(problem: TrajectoryProblem, h: np.ndarray) -> None:
    ratios = dense_ratios(problem, h)
    worst = np.unravel_index(np.argmax(ratios), ratios.shape)
    assert ratios.max() <= 1.0 + LIMIT_RTOL, f"order {worst[0]}, joint {worst[1]}: {ratios.max()}"
    assert np.all((h >= BOUNDS[0]) & (h <= BOUNDS[1]))


def simpson_objectives(problem: TrajectoryProblem, h: np.ndarray, per_span: int = 2001):
    """``(S1, S2)``: the duration and ``sum_j sqrt(mean jerk_j^2)`` by Simpson's rule per span
    on scipy's BSpline (the code uses 3-point Gauss-Legendre on its Taylor form)."""
    spline = problem.spline(h)
    edges = knot_times(h)
    total = np.zeros(spline.dof)
    for a, b in zip(edges[:-1], edges[1:]):
        t = np.clip(np.linspace(a, b, per_span), 0.0, edges[-1])
        total += simpson(spline(t, 3) ** 2, x=t, axis=0)
    return np.array([h.sum(), np.sqrt(total / edges[-1]).sum()])


def time_scaled_duration(X: np.ndarray) -> np.ndarray:
    """``c(u) * sum(u)`` for directions ``X (m, n_h)``: the duration once scaled onto the limits,
    invariant under scaling, so its minimum over directions is the minimum time."""
    return PROBLEM.evaluate(X).time_scale * X.sum(axis=1)


def slsqp_minimum_time(start: np.ndarray, per_span: int = 400) -> np.ndarray:
    """``min sum(h)`` by SLSQP with every limit imposed at ``per_span`` samples per span of
    scipy's BSpline: a relaxation of the exact problem (samples can miss a peak)."""
    x = np.linspace(0.0, 1.0, per_span)

    def margins(h: np.ndarray) -> np.ndarray:
        spline = PROBLEM.spline(h)
        edges = knot_times(h)
        t = np.clip((edges[:-1, None] + x[None] * h[:, None]).ravel(), 0.0, edges[-1])
        return np.concatenate([(1.0 - np.abs(spline(t, r)) / BANDS[r]).ravel() for r in range(4)])

    found = optimize.minimize(
        np.sum,
        start,
        jac=np.ones_like,
        method="SLSQP",
        bounds=[BOUNDS] * start.size,
        constraints=[{"type": "ineq", "fun": margins}],
        options={"ftol": 1e-14, "maxiter": 200},
    )
    return found.x


def hypervolume(F: np.ndarray, reference: np.ndarray) -> float:
    """Area dominated by the points ``F (m, 2)`` (minimised) and bounded by ``reference``."""
    F = F[np.all(F < reference, axis=1)]
    F = F[np.argsort(F[:, 0], kind="stable")]
    area, level = 0.0, reference[1]
    for t, j in F:
        if j < level:
            area += (reference[0] - t) * (level - j)
            level = j
    return area


def weakly_dominated_by(f: np.ndarray, F: np.ndarray, rtol: float = 0.0) -> bool:
    return bool(np.any(np.all(F <= f * (1.0 + rtol), axis=1)))


# ----------------------------------------------------------------------------------------------
# fixtures
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def swarm(paper_swarm) -> hp.PlanResult:
    return paper_swarm


@pytest.fixture(scope="module")
def hybrid(paper_hybrid) -> hp.PlanResult:
    return paper_hybrid


@pytest.fixture(scope="module")
def refined_members(swarm):
    """``(original, budget, Refinement)`` for four members spread over the swarm's front, both
    budgets."""
    refiner = Refiner(PROBLEM)
    X = swarm.front.intervals
    picks = np.unique(np.linspace(0, len(X) - 1, 4).round().astype(int))
    return [
        (X[i], budget, refiner.refine(X[i], budget)) for i in picks for budget in ("time", "jerk")
    ]


@pytest.fixture(scope="module")
def fastest():
    return Refiner(PROBLEM).solve(travel_start(PROBLEM), "time")


@pytest.fixture(scope="module")
def reference():
    return reference_front(PROBLEM, points=8)


@pytest.fixture(scope="module")
def scene_c():
    """Scene (c)'s checker, the obstacle-free fastest trajectory through its via-points and the
    distances ``(k, links, parts)`` of every pair at 151 samples of it."""
    via, obstacles = paper.obstacle_scene("c")
    checker = hp.CollisionChecker(hp.puma560(), obstacles, puma560_link_boxes())
    free = TrajectoryProblem(via, LIMITS, BOUNDS)
    spline = free.spline(Refiner(free).solve(travel_start(free), "time").intervals)
    t = np.linspace(0.0, spline.duration, 151)
    Q = spline(t, 0)
    pairs = [(b, o) for b in range(len(checker.links)) for o in range(len(checker.parts))]
    D = np.array([[checker.pair(q, b, o).distance for b, o in pairs] for q in Q])
    return checker, via, spline, t, D.reshape(len(Q), len(checker.links), len(checker.parts))


@pytest.fixture(scope="module")
def scene_c_configurations(scene_c):
    """Three configurations near the via-points, then the deepest penetration of each obstacle
    part along the obstacle-free optimum."""
    checker, via, spline, t, D = scene_c
    rng = np.random.default_rng(7)
    near = via[rng.integers(0, via.shape[0], 3)] + rng.normal(0.0, 0.05, (3, via.shape[1]))
    deepest = [np.unravel_index(np.argmin(D[:, :, o]), D.shape[:2])[0] for o in range(D.shape[2])]
    return np.vstack([near, spline(t[deepest], 0)])


@pytest.fixture(scope="module")
def scene_a(fastest):
    """Scene (a) (the benchmark's via-points, one sphere) with a 1 cm margin; its obstacle-free
    fastest trajectory is ``fastest``. Returns the problem, the checker, ``refine`` and
    ``solve(..., "time")`` from that trajectory."""
    via, obstacles = paper.obstacle_scene("a")
    np.testing.assert_array_equal(via, VIA)
    checker = hp.CollisionChecker(hp.puma560(), obstacles, puma560_link_boxes())
    problem = TrajectoryProblem(via, LIMITS, BOUNDS, collision=checker, margin=MARGIN)
    refiner = Refiner(problem)
    h = fastest.intervals
    return problem, checker, refiner.refine(h), refiner.solve(h, "time")


# ----------------------------------------------------------------------------------------------
# one member
# ----------------------------------------------------------------------------------------------


def test_refined_members_are_never_worse_and_feasible_under_a_dense_check(refined_members):
    for original, _, record in refined_members:
        np.testing.assert_allclose(record.before, simpson_objectives(PROBLEM, original), rtol=1e-6)
        assert record.violation_before == 0  # the swarm's front is feasible here
        if record.accepted:
            assert record.violation_after == 0
            assert np.all(record.after <= record.before)
            assert_dense_feasible(PROBLEM, record.intervals)
            after = simpson_objectives(PROBLEM, record.intervals)
            np.testing.assert_allclose(record.after, after, rtol=1e-6)
        else:
            np.testing.assert_array_equal(record.intervals, original)
            np.testing.assert_array_equal(record.after, record.before)
            assert record.violation_after == record.violation_before
            assert record.message.startswith("kept the member")


def test_refinement_improves_the_objective_it_minimises(refined_members):
    # A 10-iteration swarm is far from the front: each budget should gain somewhere.
    for budget, minimised in (("time", 1), ("jerk", 0)):
        gains = [
            1.0 - r.after[minimised] / r.before[minimised]
            for _, form, r in refined_members
            if form == budget and r.accepted
        ]
        assert gains and max(gains) > 1e-3, (budget, gains)


def test_time_budget_is_spent_in_full(refined_members):
    # Slowing every interval by c > 1 divides S2 by c**3 and keeps every limit met, so the
    # least S2 within S1 <= T uses all of T (unless an interval sits at its upper bound).
    for _, budget, record in refined_members:
        if budget == "time" and record.accepted and np.all(record.intervals < BOUNDS[1]):
            np.testing.assert_allclose(record.after[0], record.before[0], rtol=1e-6)


def test_minimum_time_has_an_active_limit_and_no_descent_direction(fastest):
    assert fastest.feasible
    assert fastest.status == "Solve_Succeeded"
    h = fastest.intervals
    assert_dense_feasible(PROBLEM, h)
    ratios = dense_ratios(PROBLEM, h)
    assert ratios.max() >= 1.0 - 1e-6  # otherwise every interval could shrink
    # First-order optimality of the scale-invariant duration c(u) sum(u): no direction, along
    # the axes or random, lowers it.
    rng = np.random.default_rng(3)
    directions = np.vstack([np.eye(h.size), -np.eye(h.size), rng.normal(size=(16, h.size))])
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    base = time_scaled_duration(h[None])[0]
    for step in (1e-3, 1e-5):
        moved = time_scaled_duration(h * (1.0 + step * directions))
        assert np.all(moved >= base * (1.0 - 1e-9)), (step, moved.min() / base - 1.0)


def test_minimum_time_agrees_with_slsqp(fastest):
    T = fastest.intervals.sum()
    starts = [travel_start(PROBLEM), np.full(PROBLEM.n_var, 2.0)]
    found = np.array([slsqp_minimum_time(start) for start in starts])
    relaxed = found.sum(axis=1)  # optimum with the limits only at samples
    scaled = time_scaled_duration(found)  # the same directions on the exact limits: feasible
    lower, upper = relaxed.min(), scaled.min()
    assert lower <= upper
    # Ipopt's limits sit 1e-8 inside the true ones, which costs at most that much time.
    assert lower <= T * (1.0 + 1e-8)
    assert T <= upper * (1.0 + 2e-8)
    np.testing.assert_allclose(T, upper, rtol=1e-5)


# ----------------------------------------------------------------------------------------------
# the distance callback
# ----------------------------------------------------------------------------------------------


def central_difference(checker, q: np.ndarray, link: int, part: int, eps: float = 1e-6):
    rows = [
        checker.pair(q + eps * e, link, part).distance
        - checker.pair(q - eps * e, link, part).distance
        for e in np.eye(q.size)
    ]
    return np.array(rows) / (2.0 * eps)


def test_scene_c_optimum_penetrates_every_obstacle(scene_c):
    # The configurations below are meant to include penetrations of each part.
    D = scene_c[4]
    assert np.all(D.min(axis=(0, 1)) < 0)


def test_distance_gradient_matches_central_differences(scene_c, scene_c_configurations):
    checker = scene_c[0]
    for q in scene_c_configurations:
        for link in range(len(checker.links)):
            for part, shape in enumerate(checker.parts):
                distance, gradient = pair_distance_gradient(checker, q, link, part)
                assert distance == checker.pair(q, link, part).distance
                # GJK on a curved surface gives the witness point to ~1e-6 only.
                atol = 1e-5 if isinstance(shape, Cylinder) else 1e-7
                np.testing.assert_allclose(
                    gradient,
                    central_difference(checker, q, link, part),
                    rtol=0,
                    atol=atol,
                    err_msg=f"link {link}, part {part}, distance {distance}, q {q.tolist()}",
                )


def test_distance_callback_jacobian_is_the_stacked_gradients(scene_c, scene_c_configurations):
    checker = scene_c[0]
    dof = checker.robot.dof
    links, parts = len(checker.links), len(checker.parts)
    pairs = [(b, o) for _ in scene_c_configurations for b in range(links) for o in range(parts)]
    Q = np.repeat(scene_c_configurations, links * parts, axis=0)  # (K, dof), one per pair
    callback = DistanceCallback(checker, pairs)
    x = ca.MX.sym("q", dof * len(pairs))
    function = ca.Function("f", [x], [callback(x), ca.jacobian(callback(x), x)])
    value, jacobian = (np.asarray(ca.DM(v).full()) for v in function(Q.ravel()))
    expected_value = np.zeros(len(pairs))
    expected_jacobian = np.zeros((len(pairs), dof * len(pairs)))
    for k, (q, (b, o)) in enumerate(zip(Q, pairs)):
        expected_value[k], expected_jacobian[k, k * dof : (k + 1) * dof] = pair_distance_gradient(
            checker, q, b, o
        )
    np.testing.assert_allclose(value.ravel(), expected_value, rtol=0, atol=1e-12)
    np.testing.assert_allclose(jacobian, expected_jacobian, rtol=0, atol=1e-12)


def test_pair_batch_matches_one_pair_at_a_time(scene_c, scene_c_configurations):
    checker = scene_c[0]
    links, parts = len(checker.links), len(checker.parts)
    rng = np.random.default_rng(3)
    # Every pair at every configuration, in a shuffled order (rows need not be grouped).
    rows = [(q, b, o) for q in scene_c_configurations for b in range(links) for o in range(parts)]
    rows = [rows[i] for i in rng.permutation(len(rows))]
    Q = np.array([q for q, _, _ in rows])
    pairs = [(b, o) for _, b, o in rows]
    distance, point, normal = checker.pair_batch(Q, pairs)
    for k, (q, b, o) in enumerate(rows):
        one = checker.pair(q, b, o)
        np.testing.assert_allclose(distance[k], one.distance, rtol=0, atol=1e-12)
        np.testing.assert_allclose(point[k], one.point_link, rtol=0, atol=1e-12)
        np.testing.assert_allclose(normal[k], one.normal, rtol=0, atol=1e-12)
    assert np.any(distance < 0) and np.any(distance > 0)  # penetrations and clear pairs
    empty = checker.pair_batch(np.zeros((0, checker.robot.dof)), [])
    assert [a.shape for a in empty] == [(0,), (0, 3), (0, 3)]
    with pytest.raises(InvalidInput, match="one configuration per pair"):
        checker.pair_batch(Q[:2], pairs[:3])
    with pytest.raises(InvalidInput, match="out of range"):
        checker.pair_batch(Q[:1], [(links, 0)])


def test_distance_callback_reports_a_non_finite_configuration_as_nan(scene_c):
    checker, _, spline, t, _ = scene_c
    Q = spline(t[[10, 60, 120]], 0)
    Q[1, 2] = np.nan  # Ipopt's probe of a failed step
    pairs = [(0, 0), (2, 1), (3, 2)]
    callback = DistanceCallback(checker, pairs)
    x = ca.MX.sym("q", checker.robot.dof * len(pairs))
    function = ca.Function("f", [x], [callback(x), ca.jacobian(callback(x), x)])
    value, jacobian = (np.asarray(ca.DM(v).full()) for v in function(Q.ravel()))
    dof = checker.robot.dof
    assert np.isnan(value[1, 0]) and not np.any(jacobian[1])
    for k in (0, 2):
        d, g = pair_distance_gradient(checker, Q[k], *pairs[k])
        assert value[k, 0] == pytest.approx(d, abs=1e-12)
        np.testing.assert_allclose(jacobian[k, k * dof : (k + 1) * dof], g, rtol=0, atol=1e-12)


def test_distances_stay_finite_and_continuous_through_penetrations(scene_c):
    # Along every stretch where a pair penetrates, the signed distance the refinement
    # constrains must be a finite, Lipschitz function of q (no point of a link box is farther
    # than REACH from a joint axis that moves it).
    checker, _, spline, t, D = scene_c
    for link, part in zip(*np.nonzero(D.min(axis=0) < 0)):
        inside = np.flatnonzero(D[:, link, part] < 0)
        stretch = np.linspace(t[max(inside[0] - 1, 0)], t[min(inside[-1] + 1, t.size - 1)], 400)
        Q = spline(stretch, 0)
        found = [pair_distance_gradient(checker, q, link, part) for q in Q]
        d = np.array([f[0] for f in found])
        gradients = np.array([f[1] for f in found])
        where = f"link {link}, part {part}"
        bad = np.flatnonzero(~(np.abs(d) < 1.0))
        assert bad.size == 0, f"{where}: d = {d[bad[0]]} at q = {Q[bad[0]].tolist()}"
        assert np.all(np.isfinite(gradients)), where
        assert np.all(np.abs(np.diff(d)) <= REACH * np.abs(np.diff(Q, axis=0)).sum(axis=1)), where


# ----------------------------------------------------------------------------------------------
# obstacles
# ----------------------------------------------------------------------------------------------


def dense_clearance(checker, problem: TrajectoryProblem, h: np.ndarray, k: int = 3000) -> float:
    spline = problem.spline(h)
    return float(checker.distances(spline(np.linspace(0.0, spline.duration, k), 0)).distance.min())


def test_obstacle_free_optimum_collides_in_scene_a(scene_a, fastest):
    problem, checker, _, _ = scene_a
    found = problem.evaluate(fastest.intervals[None])
    assert found.violation[0] > 0 and found.clearance[0] < 0
    assert dense_clearance(checker, problem, fastest.intervals) < 0


def test_refinement_pushes_the_clearance_to_the_margin(scene_a, fastest):
    problem, checker, record, solution = scene_a
    assert record.accepted and record.violation_before > 0 and record.violation_after == 0
    assert solution.feasible
    for h in (record.intervals, solution.intervals):
        assert problem.evaluate(h[None]).violation[0] == 0
        assert problem.certified_clearance(h[None])[0] >= MARGIN
        assert dense_clearance(checker, problem, h) >= MARGIN
        assert_dense_feasible(problem, h)
    # An obstacle adds constraints: it cannot beat the obstacle-free minimum time.
    assert solution.intervals.sum() >= fastest.intervals.sum() * (1.0 - 1e-9)


@pytest.fixture(scope="module")
def scene_c_members():
    """A small swarm's front on scene (c) (its members pass close to the obstacles): the problem
    and three feasible members, the fastest, the middle one and the smoothest."""
    via, obstacles = paper.obstacle_scene("c")
    swarm = hp.SwarmConfig(size=30, iterations=15, repository=30)
    config = hp.PlannerConfig(swarm=swarm, seed=3, interval_bounds=BOUNDS)
    result = hp.plan(via, obstacles, limits=LIMITS, config=config)
    front = result.front
    feasible = np.flatnonzero(front.violation == 0)
    order = feasible[np.argsort(front.objectives[feasible, 0])]
    assert order.size >= 3
    return result.problem, front.intervals[order[[0, order.size // 2, -1]]]


# The members the default swarm (seed 0) selects in scenes (b) and (c), certified 0.5 and 0.8 mm
# clear: from them, steps of the exchange loop without a trust region went up to 0.37 m into an
# obstacle, and the solves ended with a worse member or none.
CLOSE_MEMBERS = {
    "b": [1.904984012173243, 4.906814707062441, 2.091237580080561, 4.013955668797003, 0.459919406],
    "c": [0.05, 5.0, 2.868314093941516, 5.0, 0.77326265163486],
}


@pytest.mark.parametrize("scene", sorted(CLOSE_MEMBERS))
def test_refinement_with_obstacles_never_loses_ground(scene):
    """From a feasible member every accepted step is feasible and better: the result meets the
    budget, lowers the jerk and passes a dense check of limits and clearance."""
    via, obstacles = paper.obstacle_scene(scene)
    checker = hp.CollisionChecker(hp.puma560(), obstacles, puma560_link_boxes())
    problem = TrajectoryProblem(via, LIMITS, BOUNDS, collision=checker)
    h = np.array(CLOSE_MEMBERS[scene])
    start = problem.evaluate(h[None])
    assert start.violation[0] == 0
    F0 = start.objectives[0]
    sol = Refiner(problem).solve(h, "jerk", float(F0[0]))
    assert sol.feasible
    F1 = sol.evaluation.objectives[0]
    assert F1[0] <= F0[0] and F1[1] < F0[1]
    assert problem.certified_clearance(sol.intervals[None])[0] > problem.margin
    assert dense_clearance(checker, problem, sol.intervals) > problem.margin
    assert_dense_feasible(problem, sol.intervals)


def test_a_rounds_linearised_distances_match_coal_in_value_and_slope_at_its_iterate(
    scene_c_members,
):
    """In a trust region the NLP takes each working-set distance linearised at the round's
    iterate: at that iterate it equals coal's distance at the spline's configuration (scipy's
    BSpline, an independent construction), and its slope along a change of the intervals
    equals the central difference of coal's distances; away from it it errs to second order."""
    problem, members = scene_c_members
    checker = problem.collision
    loop = ExchangeLoop(problem, RefineConfig())
    h = members[1]
    target = problem.margin + 0.002
    built, limits, distances = loop._working_sets(h, target, None)
    held = loop._held(distances, built, target, True, 1.0)
    assert held is not None and held.gradient is not None and len(held.pairs) >= 3
    solver, _, _ = loop.nlp.build(limits, held, "jerk", float(built.duration[0]))
    assert solver.callback is None  # no coal inside Ipopt
    (graph,) = loop.nlp._graphs.values()
    # The round's distance rows follow its limit rows and its budget row.
    first = graph.k_lim + 1
    rows = graph.function(loop.nlp._h, solver.parameters)[1][first : first + len(held.pairs)]
    g = ca.Function("g", [loop.nlp._h], [rows])

    def configurations(hh: np.ndarray) -> np.ndarray:
        """The working-set points of the spline of ``hh``, sampled by scipy's BSpline."""
        begin = np.concatenate([[0.0], np.cumsum(problem.build(hh[None]).intervals[0])])
        return problem.spline(hh)(begin[held.span] + held.x * np.diff(begin)[held.span], 0)

    def exact(hh: np.ndarray) -> np.ndarray:
        Q = configurations(hh)
        return np.array([checker.pair(q, b, o).distance for q, (b, o) in zip(Q, held.pairs)])

    assert np.max(np.abs(configurations(h) - held.at)) < 1e-9
    np.testing.assert_allclose(np.asarray(g(h)).ravel(), exact(h), rtol=0, atol=1e-9)
    direction = np.random.default_rng(5).normal(size=h.size) * h
    eps = 1e-6
    slope = (np.asarray(g(h + eps * direction) - g(h - eps * direction)).ravel()) / (2 * eps)
    central = (exact(h + eps * direction) - exact(h - eps * direction)) / (2 * eps)
    np.testing.assert_allclose(slope, central, rtol=1e-4, atol=1e-5)
    # Away from the iterate the error is of second order: halving a step of 1 % of the
    # intervals quarters it (where it is above GJK's noise). Where the closest features of a
    # pair change within the longer step, the distance is not smooth there and the error falls
    # faster still; at least a quarter on every row, and about a quarter on most.
    errors = [
        np.abs(np.asarray(g(h + step)).ravel() - exact(h + step))
        for step in (0.01 * direction, 0.005 * direction)
    ]
    clear = errors[0] > 1e-6
    assert clear.any()
    ratio = errors[0][clear] / errors[1][clear]
    assert np.all(ratio > 3.0), ratio
    assert 3.5 < np.median(ratio) < 4.5, ratio


def _linearised_round(loop, h, minimise):
    """The first linearised round from the feasible member ``h`` (distance target 2 mm above
    the margin, the other objective bounded at the member's own): its working sets, its solver
    and bounds, the shared graph it runs on and the budget."""
    problem = loop.problem
    target = problem.margin + 0.002
    built, limits, distances = loop._working_sets(h, target, None)
    held = loop._held(distances, built, target, True, 1.0)
    assert held is not None and held.gradient is not None
    budget = float(built.duration[0]) if minimise == "jerk" else float(built.jerk_objective[0])
    solver, lbg, ubg = loop.nlp.build(limits, held, minimise, budget)
    assert solver.graph is not None and solver.graph.solver is solver.solver
    return limits, held, solver, lbg, ubg, solver.graph, budget


@pytest.mark.parametrize("minimise", ["jerk", "time"])
def test_a_linearised_rounds_shared_graph_is_the_rounds_own_nlp(scene_c_members, minimise):
    """A round with linearised distances is solved on a graph shared by every round of its
    sizes, its working sets as parameters: its objective, its rows and their Jacobian equal
    those of the round's own expressions (built from the working sets directly), and the rows
    it has room for beyond them are free."""
    problem, members = scene_c_members
    loop = ExchangeLoop(problem, RefineConfig())
    nlp = loop.nlp
    for h in members:
        limits, held, solver, lbg, ubg, graph, budget = _linearised_round(loop, h, minimise)
        f, g = (np.asarray(v).ravel() for v in graph.function(h, solver.parameters))
        own_objective = nlp._jerk if minimise == "jerk" else nlp._duration
        other = nlp._duration if minimise == "jerk" else nlp._jerk
        q = ca.mtimes(ca.DM(nlp.rows(held.span, held.x)), nlp._coeffs)  # (K, dof)
        own_distances = ca.DM(held.value) + ca.sum2(ca.DM(held.gradient) * (q - ca.DM(held.at)))
        own_rows = ca.vertcat(nlp._limit_values(limits), other, own_distances)
        own = ca.Function("own", [nlp._h], [own_objective, own_rows, ca.jacobian(own_rows, nlp._h)])
        f0, g0, J0 = (np.asarray(v) for v in own(h))
        k, n = limits.span.size, len(held.pairs)
        used = np.r_[:k, graph.k_lim : graph.k_lim + 1 + n]
        np.testing.assert_allclose(f, f0.ravel(), rtol=1e-12)
        np.testing.assert_allclose(g[used], g0.ravel(), rtol=0, atol=1e-12)
        rows = graph.function(nlp._h, solver.parameters)[1]
        jacobian = ca.Function("J", [nlp._h], [ca.jacobian(rows, nlp._h)])
        np.testing.assert_allclose(np.asarray(jacobian(h))[used], J0, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(lbg[used[k:]][1:], held.bound)
        # The budget row sits 1e-8 inside, like the limits: the SQP ends on its active rows.
        assert budget * (1 - 2e-8) < ubg[graph.k_lim] < budget
        free = np.setdiff1d(np.arange(g.size), used)
        assert np.all(np.isinf(lbg[free])) and np.all(np.isinf(ubg[free]))


@pytest.mark.parametrize("minimise", ["jerk", "time"])
def test_a_linearised_round_solved_by_the_sqp_is_as_good_as_ipopt(scene_c_members, minimise):
    """The SQP that solves a linearised round (DAQP's QPs) against Ipopt on the same NLP, both
    from the member in a trust region of 0.2: the SQP's point holds every row and bound to the
    tolerance and its objective is not above Ipopt's beyond rounding (1e-8 relative; measured
    1e-12 to 2e-10 below it)."""
    problem, members = scene_c_members
    loop = ExchangeLoop(problem, RefineConfig())
    nlp = loop.nlp
    for h in members:
        _, _, solver, lbg, ubg, graph, _ = _linearised_round(loop, h, minimise)
        x, p = ca.MX.sym("x", problem.n_var), ca.MX.sym("p", solver.parameters.size)
        f, g = graph.function(x, p)
        # Ipopt as the refinement sets it up, with no relaxation of the bounds.
        ipopt = ca.nlpsol("ipopt", "ipopt", {"x": x, "p": p, "f": f, "g": g}, nlp._options())
        low = np.maximum(problem.lower, 0.8 * h)
        high = np.minimum(problem.upper, 1.2 * h)
        bounds = {"x0": h, "lbx": low, "ubx": high, "lbg": lbg, "ubg": ubg}
        sqp = graph.solver  # the SQP alone, not RoundSolver (which could fall back to Ipopt)
        ours = sqp(p=solver.parameters, **bounds)
        theirs = ipopt(p=solver.parameters, **bounds)
        assert sqp.stats()["success"] or sqp.stats()["return_status"] == SQP_STALLED
        assert ipopt.stats()["success"]
        x_ours = np.asarray(ours["x"]).ravel()
        f_ours, g_ours = (np.asarray(v).ravel() for v in graph.function(x_ours, solver.parameters))
        assert np.all(x_ours >= low - 1e-10) and np.all(x_ours <= high + 1e-10)
        assert np.all(g_ours >= lbg - 1e-9) and np.all(g_ours <= ubg + 1e-9)
        f_theirs = float(theirs["f"])
        assert f_ours[0] <= f_theirs + 1e-8 * abs(f_theirs)
        # And the step is worth taking: the member is not already the round's optimum.
        assert f_theirs < float(graph.function(h, solver.parameters)[0])


def test_a_round_the_sqp_does_not_solve_goes_to_ipopt(scene_c_members):
    """Where the linearised round's SQP ends unsolved (here: one iteration allowed), the round
    is solved again by Ipopt from the same start, and its statistics are Ipopt's."""
    problem, members = scene_c_members
    loop = ExchangeLoop(problem, RefineConfig())
    h = members[1]
    _, _, solver, lbg, ubg, graph, _ = _linearised_round(loop, h, "jerk")
    options = {**_sqp_options(RefineConfig()), "max_iter": 1}
    one_step = ca.nlpsol("one_step", "sqpmethod", graph._problem, options)
    bounds = {"x0": h, "lbx": 0.8 * h, "ubx": 1.2 * h, "lbg": lbg, "ubg": ubg}
    out = RoundSolver(one_step, None, solver.parameters, graph)(**bounds)
    assert one_step.stats()["return_status"] == "Maximum_Iterations_Exceeded"
    ipopt = graph.ipopt(p=solver.parameters, **bounds)
    np.testing.assert_array_equal(np.asarray(out["x"]), np.asarray(ipopt["x"]))
    round_solver = RoundSolver(one_step, None, solver.parameters, graph)
    round_solver(**bounds)
    assert round_solver.stats()["return_status"] == "Solve_Succeeded"
    assert round_solver.stats()["iter_count"] == graph.ipopt.stats()["iter_count"]


@pytest.mark.parametrize("rounds", [1, 2])
def test_a_kept_member_says_whether_it_was_shown_optimal(scene_c_members, rounds):
    """With few rounds a solve may end before any step is accepted: the member is then kept, as
    ALREADY_OPTIMAL only when Ipopt's last solve ended inside the trust region (CONVERGED),
    else as NO_BETTER_STEP; an accepted result weakly dominates its member."""
    problem, members = scene_c_members
    refiner = Refiner(problem, RefineConfig(max_rounds=rounds))
    for h in members:
        record = refiner.refine(h)
        if record.accepted:
            assert record.reason is hp.RefineReason.IMPROVED
            assert np.all(record.after <= record.before) and record.violation_after == 0
        else:
            np.testing.assert_array_equal(record.intervals, h)
            np.testing.assert_array_equal(record.after, record.before)
            shown = record.outcome is hp.SolveOutcome.CONVERGED
            expected = hp.RefineReason.ALREADY_OPTIMAL if shown else hp.RefineReason.NO_BETTER_STEP
            assert record.reason is expected


# ----------------------------------------------------------------------------------------------
# the planner
# ----------------------------------------------------------------------------------------------


def test_refine_all_keeps_the_swarm_front_and_records_every_solve(hybrid, swarm):
    np.testing.assert_array_equal(hybrid.swarm_front.intervals, swarm.front.intervals)
    m = len(hybrid.swarm_front)
    records = hybrid.refinements
    kinds = [r.kind for r in records]
    assert kinds[:m] == [hp.SolveKind.MEMBER] * m
    assert kinds[m : m + 2] == [hp.SolveKind.ANCHOR] * 2  # the front is feasible
    assert set(kinds[m + 2 :]) <= {hp.SolveKind.GAP}
    assert len(kinds[m + 2 :]) <= RefineConfig().fill_gaps
    for record, f in zip(records[:m], hybrid.swarm_front.objectives):
        np.testing.assert_array_equal(record.before, f)
        # RefineConfig's default budget "time": min S2 within the member's duration.
        assert record.minimised == "jerk" and record.bound == f[0]
    # The anchors: the fastest and the smoothest trajectory, each objective alone.
    assert [(r.minimised, r.bound) for r in records[m : m + 2]] == [
        ("time", np.inf),
        ("jerk", np.inf),
    ]
    for record in records[m + 2 :]:  # a gap filler: min S2 within the gap's middle duration
        assert record.minimised == "jerk" and record.before[0] < record.bound
    for record in records:
        assert record.accepted == (
            record.reason in (hp.RefineReason.IMPROVED, hp.RefineReason.ADDED)
        )
        added = record.kind is not hp.SolveKind.MEMBER
        assert record.reason in (
            (hp.RefineReason.ADDED, hp.RefineReason.INFEASIBLE_RESULT)
            if added
            else tuple(set(hp.RefineReason) - {hp.RefineReason.ADDED})
        )
        if not record.accepted:  # nothing changed: what is returned is where it started
            np.testing.assert_array_equal(record.after, record.before)
            assert record.violation_after == record.violation_before
    assert hybrid.timings["refinement"] > 0 and hybrid.timings["swarm"] > 0


def test_refine_all_front_dominates_the_swarm_front(hybrid, swarm):
    front, before = hybrid.front, swarm.front
    ref = PROBLEM.reference_point
    feasible = front.objectives[front.violation == 0]
    hv = hypervolume(feasible, ref)
    np.testing.assert_allclose(hybrid.metrics.hypervolume, hv, rtol=1e-12)
    assert hv >= hypervolume(before.objectives[before.violation == 0], ref)
    assert hv >= hybrid.swarm_metrics.hypervolume
    assert hybrid.metrics.min_time <= hybrid.swarm_metrics.min_time
    # Each member was replaced by one at least as good, then the set was filtered.
    for f in before.objectives[before.violation == 0]:
        assert weakly_dominated_by(f, feasible), f


@pytest.mark.parametrize("which", ["swarm", "hybrid", "reference"])
def test_no_front_holds_two_members_equal_to_rounding(which, swarm, hybrid, reference):
    F = {"swarm": swarm.front, "hybrid": hybrid.front, "reference": reference}[which].objectives
    for i, j in itertools.combinations(range(len(F)), 2):
        apart = np.abs(F[i] - F[j]) > 1e-12 * np.maximum(np.abs(F[i]), np.abs(F[j]))
        assert np.any(apart), (i, j, F[i], F[j])


def test_refined_front_is_feasible_under_a_dense_check(hybrid):
    front = hybrid.front
    assert np.all(front.violation == 0)
    for h, f in zip(front.intervals, front.objectives):
        assert_dense_feasible(PROBLEM, h)
        np.testing.assert_allclose(f, simpson_objectives(PROBLEM, h), rtol=1e-6)
    F = front.objectives
    assert np.all(np.diff(F[:, 0]) > 0) and np.all(np.diff(F[:, 1]) < 0)


def test_refine_all_is_deterministic(hybrid):
    config = hp.PlannerConfig(swarm=SMALL, interval_bounds=BOUNDS, seed=SEED, refine="all")
    again = hp.plan(VIA, limits=LIMITS, config=config)
    np.testing.assert_array_equal(again.front.intervals, hybrid.front.intervals)
    assert again.selected == hybrid.selected
    assert [r.accepted for r in again.refinements] == [r.accepted for r in hybrid.refinements]


def test_refine_members_without_anchors_or_gaps_is_one_solve_per_member(swarm):
    refine = RefineConfig(members="all", budget="jerk", anchors=False, fill_gaps=0)
    config = hp.PlannerConfig(swarm=SMALL, interval_bounds=BOUNDS, seed=SEED, refine=refine)
    seen = []
    result = hp.plan(VIA, limits=LIMITS, config=config, refine_callback=seen.append)
    assert seen == list(result.refinements)  # progress: every record, in order, as it ends
    assert len(result.refinements) == len(swarm.front)
    # Budget "jerk": min S1 within each feasible member's jerk.
    assert all(r.minimised == "time" for r in result.refinements)
    for r, f, cv in zip(result.refinements, swarm.front.objectives, swarm.front.violation):
        assert r.bound == (f[1] if cv == 0 else np.inf)
    for f in swarm.front.objectives:
        assert weakly_dominated_by(f, result.front.objectives), f


def test_refine_selected_changes_only_the_selected_member(swarm):
    config = hp.PlannerConfig(swarm=SMALL, interval_bounds=BOUNDS, seed=SEED, refine="selected")
    result = hp.plan(VIA, limits=LIMITS, config=config)
    np.testing.assert_array_equal(result.swarm_front.intervals, swarm.front.intervals)
    (record,) = result.refinements
    k = swarm.selected
    np.testing.assert_array_equal(record.before, swarm.front.objectives[k])
    others = np.delete(swarm.front.intervals, k, axis=0)
    others_f = np.delete(swarm.front.objectives, k, axis=0)
    kept = 0
    for h in result.front.intervals:
        if np.array_equal(h, record.intervals):
            kept += 1
        else:
            assert any(np.array_equal(h, g) for g in others), h
    assert kept == 1
    # A swarm member drops out only if the refined member dominates it.
    for h, f in zip(others, others_f):
        present = any(np.array_equal(h, g) for g in result.front.intervals)
        assert present or np.all(record.after <= f), f
    # The selection is made again over the new front: the largest summed Z-type membership of
    # eq. (18), thresholds at each objective's range over the front.
    F = result.front.objectives
    t = (F - F.min(axis=0)) / (F.max(axis=0) - F.min(axis=0))
    membership = np.where(t <= 0.5, 1.0 - 2.0 * t**2, 2.0 * (t - 1.0) ** 2).sum(axis=1)
    assert result.selected == int(np.argmax(membership))
    np.testing.assert_allclose(result.front.membership, membership / membership.max(), rtol=1e-12)


# ----------------------------------------------------------------------------------------------
# the reference front
# ----------------------------------------------------------------------------------------------


def test_reference_front_is_feasible_sorted_non_dominated_and_starts_at_the_fastest(
    fastest, reference
):
    front = reference
    assert 2 <= len(front) <= 8
    F = front.objectives
    for h, f in zip(front.intervals, F):
        assert PROBLEM.evaluate(h[None]).violation[0] == 0
        assert_dense_feasible(PROBLEM, h)
        np.testing.assert_allclose(f, simpson_objectives(PROBLEM, h), rtol=1e-6)
    assert np.all(np.diff(F[:, 0]) > 0)
    for i, f in enumerate(F):
        others = np.delete(F, i, axis=0)
        assert not np.any(np.all(others <= f, axis=1)), f
    np.testing.assert_allclose(F[0, 0], fastest.intervals.sum(), rtol=1e-9)


# ----------------------------------------------------------------------------------------------
# bad input
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"members": "some"}, "members"),
        ({"budget": "speed"}, "budget"),
        ({"anchors": 1}, "anchors"),
        ({"max_rounds": 0}, "max_rounds"),
        ({"max_rounds": 2.5}, "max_rounds"),
        ({"max_rounds": True}, "max_rounds"),
        ({"max_iterations": -3}, "max_iterations"),
        ({"tolerance": 0.0}, "tolerance"),
        ({"tolerance": 1.0}, "tolerance"),
        ({"tolerance": "1e-8"}, "tolerance"),
        ({"tolerance": float("nan")}, "tolerance"),
    ],
)
def test_refine_config_rejects_bad_fields_by_name(kwargs, field):
    with pytest.raises(InvalidInput, match=field):
        RefineConfig(**kwargs)
    with pytest.raises(ValueError):
        RefineConfig(**kwargs)


def test_refiner_rejects_bad_budget_and_member():
    refiner = Refiner(PROBLEM)
    h = travel_start(PROBLEM)
    with pytest.raises(InvalidInput, match="budget"):
        refiner.refine(h, budget="speed")
    with pytest.raises(InvalidInput, match="minimise"):
        refiner.solve(h, "speed")
    for bad in (h[:-1], np.vstack([h, h]), np.append(h, 1.0)):
        with pytest.raises(InvalidInput, match="shape"):
            refiner.refine(bad)
    with pytest.raises(InvalidInput, match="positive"):
        refiner.refine(np.where(np.arange(h.size) == 2, -1.0, h))
    with pytest.raises(InvalidInput, match="TrajectoryProblem"):
        Refiner("problem")
    with pytest.raises(InvalidInput, match="RefineConfig"):
        Refiner(PROBLEM, {"members": "all"})
    with pytest.raises(InvalidInput, match="points"):
        reference_front(PROBLEM, points=1)


# ----------------------------------------------------------------------------------------------
# critical points
# ----------------------------------------------------------------------------------------------


def brent_maximum(poly: np.ndarray, samples: int = 2001) -> float:
    """``max |p|`` on ``[0, 1]`` for ascending coefficients ``poly``: dense samples, each local
    maximum polished by bounded Brent between its neighbouring samples."""
    x = np.linspace(0.0, 1.0, samples)
    value = np.abs(np.polynomial.polynomial.polyval(x, poly))
    best = value.max()
    peaks = np.flatnonzero((value[1:-1] >= value[:-2]) & (value[1:-1] >= value[2:])) + 1
    for i in peaks:
        found = optimize.minimize_scalar(
            lambda s: -abs(np.polynomial.polynomial.polyval(s, poly)),
            bounds=(x[i - 1], x[i + 1]),
            method="bounded",
            options={"xatol": 1e-13},
        )
        best = max(best, -found.fun)
    return best


def test_critical_points_hold_the_largest_modulus_of_every_derivative():
    rng = np.random.default_rng(11)
    H = np.vstack(
        [
            rng.uniform(*BOUNDS, (6, PROBLEM.n_var)),
            [0.05, 5.0, 0.05, 5.0, 0.05],
            [5.0, 0.05, 5.0, 0.05, 5.0],
        ]
    )
    built = build_batch(H, VIA, np.zeros((2, 3, VIA.shape[1])), "free")
    points = critical_points(built.coeffs)
    local = np.moveaxis(built.coeffs, 2, -1)  # (m, S, dof, 6) ascending in x
    for order, x in enumerate(points):
        assert x.shape == local.shape[:-1] + (6 - order,)
        assert np.all((x >= 0.0) & (x <= 1.0))
        for index in np.ndindex(local.shape[:-1]):
            poly = np.polynomial.polynomial.polyder(local[index], order)
            at_points = np.abs(np.polynomial.polynomial.polyval(x[index], poly)).max()
            reference = brent_maximum(poly)
            scale = max(reference, 1e-12 * np.abs(poly).max())
            assert abs(at_points - reference) <= 1e-9 * scale, (order, index, at_points, reference)
