"""The selection rules on a hand-worked front, their parsing, and a plan that uses them."""

from __future__ import annotations

import numpy as np
import pytest

import hybridplan as hp
from hybridplan import paper
from hybridplan.errors import InvalidInput
from hybridplan.optimize.pareto import fuzzy_select
from hybridplan.optimize.selection import select

# Durations (s) and jerks (rad/s^3) of five members; the third violates a limit.
F = np.array([[1.0, 5.0], [2.0, 3.0], [3.0, 2.0], [4.0, 1.5], [5.0, 1.0]])
CV = np.array([0.0, 0.0, 1.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("rule", "index", "met"),
    [
        ("fastest", 0, True),
        ("time<=3.5", 1, True),  # members 0 and 1 fit, member 2 is infeasible: 1 is smoother
        ("time<=4", 3, True),  # the budget itself is allowed
        ("time<=0.5", 0, False),  # nothing that fast: the fastest, not met
        ("jerk<=2", 3, True),  # members 3 and 4 fit (2 is infeasible): 3 is faster
        ("jerk<=0.1", 4, False),  # nothing that smooth: the smoothest, not met
    ],
)
def test_budgets_pick_the_best_member_within_them(rule, index, met):
    choice = select(F, CV, hp.Selection.parse(rule))
    assert (choice.index, choice.met) == (index, met)
    assert np.isnan(choice.membership[2])  # the infeasible member has no membership


def test_the_knee_is_the_fuzzy_choice_and_nothing_feasible_is_not_met():
    assert select(F, CV, hp.Selection()).index == fuzzy_select(F, CV).index
    none = select(F, np.array([3.0, 2.0, 0.5, 4.0, 1.0]), hp.Selection.parse("fastest"))
    assert (none.index, none.met) == (2, False)  # the least violating one


def test_ties_go_to_the_other_objective():
    tied = np.array([[2.0, 4.0], [2.0, 3.0], [5.0, 1.0], [6.0, 1.0]])
    ok = np.zeros(4)
    assert select(tied, ok, hp.Selection.parse("fastest")).index == 1
    assert select(tied, ok, hp.Selection.parse("jerk<=1")).index == 2


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("knee", hp.Selection()),
        ("fastest", hp.Selection(hp.SelectRule.FASTEST)),
        ("time<=9.5", hp.Selection(hp.SelectRule.TIME, 9.5)),
        (" jerk <= 2 ", hp.Selection(hp.SelectRule.JERK, 2.0)),
    ],
)
def test_parse_reads_the_command_line_form(text, expected):
    assert hp.Selection.parse(text) == expected
    assert hp.Selection.parse(str(expected)) == expected


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("slowest", "expected 'knee', 'fastest', 'time<=T'"),
        ("time<=", "expected a number after 'time<='"),
        ("time<=nan", "expected a number after 'time<='"),
        ("jerk<=-1", "jerk budget must be"),
        ("time<=0", "time budget must be"),
    ],
)
def test_bad_selections_say_what_was_expected(text, pattern):
    with pytest.raises(InvalidInput, match=pattern):
        hp.Selection.parse(text)


def test_a_selection_rule_takes_its_bound_only_where_it_has_one():
    with pytest.raises(InvalidInput, match="takes no bound"):
        hp.Selection(hp.SelectRule.FASTEST, 3.0)
    with pytest.raises(InvalidInput, match="needs a bound"):
        hp.Selection(hp.SelectRule.TIME)
    with pytest.raises(InvalidInput, match="select must be a Selection"):
        hp.PlannerConfig(select=3)


def test_a_plan_selects_by_its_rule():
    config = hp.PlannerConfig(
        seed=0,
        interval_bounds=paper.INTERVAL_BOUNDS,
        swarm=hp.SwarmConfig(size=40, iterations=15, repository=40),
        select="time<=11",
    )
    result = hp.plan(paper.via(), limits=paper.limits(), config=config)
    assert config.selection == hp.Selection(hp.SelectRule.TIME, 11.0)
    T, J = result.front.objectives.T
    ok = (result.front.violation == 0) & (T <= 11.0)
    assert ok.any() and result.selection_met
    # Independently: the smoothest feasible member within 11 s, by its objectives.
    assert J[result.selected] == J[ok].min() and T[result.selected] <= 11.0
    assert result.trajectory.duration == pytest.approx(T[result.selected], rel=1e-12)
    assert "within T <= 11 s" in result.message
