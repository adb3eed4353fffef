"""CMOPSO: pure kernels and the loop on a constrained problem with a known front."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hybridplan.config import SwarmConfig
from hybridplan.errors import InvalidInput
from hybridplan.optimize import cmopso
from hybridplan.optimize.pareto import dominance_matrix, hypervolume_2d
from hybridplan.optimize.problem import Evaluation


def constr(X: np.ndarray, rivals=None) -> Evaluation:
    """Deb's CONSTR problem: f1 = x1, f2 = (1 + x2) / x1, x2 + 9 x1 >= 6, -x2 + 9 x1 >= 1.

    Known front: f2 = (7 - 9 f1) / f1 for f1 in [7/18, 2/3] (on g1 with x2 = 6 - 9 x1) and
    f2 = 1 / f1 for f1 in [2/3, 1] (x2 = 0).
    """
    x1, x2 = X[:, 0], X[:, 1]
    F = np.stack([x1, (1.0 + x2) / x1], axis=1)
    g = np.stack([np.maximum(6.0 - x2 - 9.0 * x1, 0.0), np.maximum(1.0 + x2 - 9.0 * x1, 0.0)], 1)
    none = np.zeros(X.shape[0])
    nan = np.full(X.shape[0], np.nan)
    return Evaluation(F, g.sum(axis=1), g[:, None, :], nan, nan, none, none, none == 0)


def constr_front(f1: np.ndarray) -> np.ndarray:
    return np.where(f1 < 2.0 / 3.0, (7.0 - 9.0 * f1) / f1, 1.0 / f1)


LOWER = np.array([0.1, 0.0])
UPPER = np.array([1.0, 5.0])
REF = np.array([1.1, 10.0])


def run_constr(seed: int, **kw) -> cmopso.Archive:
    config = SwarmConfig(**{"size": 60, "repository": 60, "iterations": 60, **kw})
    return cmopso.run(constr, LOWER, UPPER, config, np.random.default_rng(seed), REF)


def test_converges_to_the_known_constrained_front():
    archive = run_constr(1)
    assert np.all(archive.CV == 0)
    f1, f2 = archive.F[:, 0], archive.F[:, 1]
    assert f1.min() >= 7.0 / 18.0 - 1e-9
    # No member beats the true front (it is optimal), and each lies close to it.
    gap = f2 - constr_front(f1)
    assert np.all(gap >= -1e-9)
    assert np.median(gap) < 0.05  # f2 spans 1..9 on the front
    # Hypervolume against a dense sampling of the true front (60 evenly spaced true-front points
    # reach 0.992 of it, so 0.97 leaves room only for a small convergence gap).
    dense = np.linspace(7.0 / 18.0, 1.0, 20001)
    true_hv = hypervolume_2d(np.stack([dense, constr_front(dense)], axis=1), REF)
    assert hypervolume_2d(archive.F, REF) >= 0.97 * true_hv
    # The members cover both pieces of the front, end to end.
    assert f1.min() < 0.42 and f1.max() > 0.97
    assert np.any(f1 < 0.6) and np.any(f1 > 0.75)
    # The repository is mutually non-dominated.
    assert not dominance_matrix(archive.F, archive.CV).any()


def test_same_seed_same_result_and_different_seed_differs():
    a, b, c = (
        run_constr(7, iterations=10),
        run_constr(7, iterations=10),
        run_constr(8, iterations=10),
    )
    np.testing.assert_array_equal(a.X, b.X)
    np.testing.assert_array_equal(a.history.hypervolume, b.history.hypervolume)
    assert a.X.shape != c.X.shape or not np.array_equal(a.X, c.X)


def test_history_and_budget():
    archive = run_constr(3, iterations=12, size=30)
    assert archive.evaluations == 30 * 13
    h = archive.history
    assert h.archive_size.shape == (13,) and h.evaluations[-1] == archive.evaluations
    assert np.all((h.feasible_fraction >= 0) & (h.feasible_fraction <= 1))
    # The repository keeps every non-dominated member it has seen: its hypervolume never drops
    # unless the grid trims it; with repository >= swarm the first iterations cannot trim.
    assert h.hypervolume[-1] >= h.hypervolume[0]


def test_infeasible_never_wins_and_least_violating_kept_when_nothing_is_feasible():
    rng = np.random.default_rng(0)
    config = SwarmConfig(repository=10)
    X = rng.random((8, 2))
    F = rng.random((8, 2))
    CV = np.array([0.0, 0.0, 0.3, 0.1, 0.0, 2.0, 0.1, 0.0])
    ref = np.array([2.0, 2.0])
    kept = cmopso.archive_update(X, F, CV, config, rng, ref)
    assert np.all(CV[kept] == 0)
    CV2 = np.array([0.5, 0.2, 0.3, 0.2, 0.9, 2.0, 0.7, 0.4])
    kept2 = cmopso.archive_update(X, F, CV2, config, rng, ref)
    assert set(kept2.tolist()) == {1, 3}


def random_front(rng: np.random.Generator, m: int) -> np.ndarray:
    """``m`` mutually non-dominated points on a noisy convex curve."""
    f1 = np.sort(rng.uniform(1.0, 10.0, m))
    f2 = np.sort(10.0 / f1 * rng.uniform(0.9, 1.1, m))[::-1]
    return np.stack([f1, f2], axis=1)


def test_full_feasible_repository_sheds_its_least_hypervolume_contributions():
    # The greedy drop, one member at a time, rebuilt with hypervolume_2d's areas (independent
    # of the neighbour boxes the trimming uses), the two ends kept: the same members survive.
    rng = np.random.default_rng(4)
    F = random_front(rng, 40)
    X = rng.random((40, 3))
    ref = np.array([12.0, 12.0])
    config = SwarmConfig(repository=15)
    kept = cmopso.archive_update(X, F, np.zeros(40), config, rng, ref)
    alive = list(range(40))  # random_front is sorted by f1: the ends are rows 0 and 39
    while len(alive) > 15:
        total = hypervolume_2d(F[alive], ref)
        inner = alive[1:-1]
        loss = [total - hypervolume_2d(F[[j for j in alive if j != i]], ref) for i in inner]
        alive.remove(inner[int(np.argmin(loss))])
    assert kept.tolist() == alive
    assert {0, 39} <= set(kept.tolist())
    # It keeps more of the front's hypervolume than the paper's grid trimming does.
    grid = cmopso.archive_update(
        X, F, np.zeros(40), SwarmConfig(repository=15, trim="grid"), rng, ref
    )
    assert hypervolume_2d(F[kept], ref) > hypervolume_2d(F[grid], ref)
    with pytest.raises(InvalidInput, match="trim"):
        SwarmConfig(trim="crowding")


def test_swarm_on_an_infeasible_problem_returns_least_violating():
    def never(X, rivals=None):
        ev = constr(X)
        return Evaluation(
            ev.objectives,
            ev.violation + 1.0 + X[:, 1],
            ev.excess,
            ev.time_scale,
            ev.time_scale_error,
            ev.clearance,
            ev.collision,
            ev.certified,
        )

    archive = cmopso.run(
        never, LOWER, UPPER, SwarmConfig(size=20, iterations=10), np.random.default_rng(0), REF
    )
    assert np.all(archive.CV > 0)
    assert np.all(archive.CV == archive.CV.min())
    assert np.all(archive.history.hypervolume == 0)


def test_sigmoid_inertia_goes_from_0_6_to_0_1():
    c = SwarmConfig(iterations=50)
    assert math.isclose(c.inertia(0), 0.6, rel_tol=1e-12)
    assert math.isclose(c.inertia(50), 0.1, rel_tol=1e-12)
    w = [c.inertia(i) for i in range(51)]
    assert all(a > b for a, b in zip(w, w[1:]))


def test_mutation_probability_decays_from_one_to_zero():
    p = [cmopso.mutation_probability(i, 50, 0.2) for i in range(50)]
    assert p[0] == 1.0 and p[-1] == 0.0
    assert all(a >= b for a, b in zip(p, p[1:]))


def test_mutate_changes_one_coordinate_within_reach_and_bounds():
    rng = np.random.default_rng(5)
    pos = rng.uniform(0.1, 0.9, size=(200, 3))
    lower, upper = np.zeros(3), np.ones(3)
    out = cmopso.mutate(pos, lower, upper, 0.3, rng)
    changed = out != pos
    assert np.all(changed.sum(axis=1) <= 1)
    assert 0.15 < changed.any(axis=1).mean() < 0.45
    assert np.all(np.abs(out - pos) <= 0.3 + 1e-12)
    assert np.all((out >= lower) & (out <= upper))


def test_keep_in_bounds_clips_and_reflects():
    pos = np.array([[-0.5, 0.5, 1.5]])
    vel = np.array([[-1.0, 0.2, 2.0]])
    p, v = cmopso.keep_in_bounds(pos, vel, np.zeros(3), np.ones(3))
    np.testing.assert_array_equal(p, [[0.0, 0.5, 1.0]])
    np.testing.assert_array_equal(v, [[1.0, 0.2, -2.0]])


def test_velocity_update_is_the_textbook_formula():
    rng_a, rng_b = np.random.default_rng(2), np.random.default_rng(2)
    vel, pos, pb, ld = (np.full((3, 2), v) for v in (1.0, 0.0, 2.0, -1.0))
    out = cmopso.velocity_update(vel, pos, pb, ld, 0.5, 1.0, 2.0, rng_a)
    r1, r2 = rng_b.random((3, 2)), rng_b.random((3, 2))
    np.testing.assert_allclose(out, 0.5 + r1 * 2.0 - 2.0 * r2)


def test_grid_cells_span_the_range():
    F = np.array([[0.0, 10.0], [1.0, 0.0], [0.5, 5.0]])
    cells = cmopso.grid_cells(F, 7, 0.1)
    idx = np.array(np.unravel_index(cells, (7, 7))).T
    # Inflated range [-0.1, 1.1] split in 7: 0 falls in cell 0, 1 in cell 6, 0.5 in cell 3.
    np.testing.assert_array_equal(idx, [[0, 6], [6, 0], [3, 3]])


def test_leaders_prefer_sparse_cells():
    rng = np.random.default_rng(0)
    cells = np.array([0] + [1] * 4)  # one lone member, four crowded ones
    picks = cmopso.select_leaders(cells, 20000, 2.0, rng)
    p_lone = np.mean(picks == 0)
    expected = math.exp(-2) / (math.exp(-2) + math.exp(-8))
    assert abs(p_lone - expected) < 0.01
    assert np.all(np.isin(picks, np.arange(5)))


def test_fast_leaders_follow_the_fastest_feasible_member():
    cells = np.array([0, 1, 1, 2, 3, 3])
    F = np.array([[1.0, 9.0], [2.0, 5.0], [3.0, 4.0], [4.0, 3.0], [5.0, 2.0], [6.0, 1.0]])
    CV = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0])  # the fastest is infeasible
    config = SwarmConfig(size=10, fast_leaders=0.3)
    drawn = cmopso.select_leaders(cells, 10, config.leader_pressure, np.random.default_rng(4))
    chosen = cmopso.choose_leaders(cells, F, CV, config, np.random.default_rng(4))
    np.testing.assert_array_equal(chosen[:3], [1, 1, 1])  # the fastest feasible member
    np.testing.assert_array_equal(chosen[3:], drawn[3:])  # the rest from the grid, same draws
    # Nothing feasible, or no share: the grid's leaders alone.
    for cv, share in ((np.full(6, 0.5), 0.3), (CV, 0.0)):
        plain = dataclasses.replace(config, fast_leaders=share)
        again = cmopso.choose_leaders(cells, F, cv, plain, np.random.default_rng(4))
        np.testing.assert_array_equal(again, drawn)


def test_trim_empties_crowded_cells_first():
    rng = np.random.default_rng(0)
    cells = np.array([0] * 10 + [1, 2, 3])
    kept = cmopso.trim(cells, 8, 2.0, rng)
    assert kept.size == 8
    assert {10, 11, 12} <= set(kept.tolist())


def test_trim_removes_from_a_cell_with_probability_exp_pressure_members():
    # One removal from cells of 3 and 1 members: from the crowded cell with probability
    # e^(3p) / (e^(3p) + e^p), then a member of that cell uniformly.
    cells = np.array([5, 5, 9, 5])
    pressure = 0.5
    expected = np.exp(3 * pressure) / (np.exp(3 * pressure) + np.exp(pressure))
    removed = np.zeros(4)
    draws = 4000
    for seed in range(draws):
        kept = cmopso.trim(cells, 3, pressure, np.random.default_rng(seed))
        removed[np.setdiff1d(np.arange(4), kept)] += 1
    sigma = np.sqrt(expected * (1 - expected) / draws)
    assert abs(removed[[0, 1, 3]].sum() / draws - expected) < 4 * sigma
    assert np.all(np.abs(removed[[0, 1, 3]] / draws - expected / 3) < 4 * sigma)
    # Down to one member per cell and below: the counts always add up, nothing twice.
    many = np.repeat(np.arange(6), [7, 1, 3, 3, 9, 2])
    for keep in (25, 6, 1, 0):
        kept = cmopso.trim(many, keep, 2.0, np.random.default_rng(keep))
        assert kept.size == keep and np.unique(kept).size == keep


def test_swarm_with_nothing_feasible_gives_up_at_its_share_of_the_iterations():
    def never(X, rivals=None):
        ev = constr(X)
        return dataclasses.replace(ev, violation=ev.violation + 1.0)

    rng = np.random.default_rng(0)
    config = SwarmConfig(size=20, iterations=40, give_up=0.25)
    archive = cmopso.run(never, LOWER, UPPER, config, rng, REF)
    assert archive.gave_up and config.give_up_iteration == 10
    assert archive.history.archive_size.size == 11  # the initial swarm and 10 iterations
    assert archive.evaluations == 20 * 11
    # give_up = 1 runs the whole budget; a feasible problem never gives up.
    whole = cmopso.run(never, LOWER, UPPER, dataclasses.replace(config, give_up=1.0), rng, REF)
    assert not whole.gave_up and whole.evaluations == 20 * 41
    solvable = cmopso.run(constr, LOWER, UPPER, config, rng, REF)
    assert not solvable.gave_up and solvable.evaluations == 20 * 41


@pytest.mark.parametrize(
    "bad",
    [{"size": 0}, {"iterations": -1}, {"mutation_rate": 0.0}, {"give_up": 0.0}, {"give_up": 1.5}],
)
def test_swarm_config_rejects_bad_values(bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        SwarmConfig(**bad)
