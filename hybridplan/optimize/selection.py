"""Which member of a front a plan selects: the fuzzy knee, the fastest, or a budget's best.

:func:`select` applies a :class:`hybridplan.config.Selection` to a front's objectives and
violations. Only feasible members are eligible; without one, the least violating member stands
(the fuzzy rule's choice), and the choice says the rule was not met.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Selection, SelectRule
from .pareto import fuzzy_select


@dataclass(frozen=True)
class Choice:
    """The selected member ``index``, the fuzzy ``membership`` of every member (``nan`` for
    infeasible ones), whether the rule was ``met`` (a feasible member within the budget) and
    a ``message`` for people."""

    index: int
    membership: np.ndarray
    met: bool
    message: str


def select(F: np.ndarray, CV: np.ndarray, selection: Selection | None = None) -> Choice:
    """The member of the front ``F`` ``(m, 2)`` (s, rad/s^3; violations ``CV`` ``(m,)``) that
    ``selection`` picks (``None``: the fuzzy knee)."""
    fuzzy = fuzzy_select(F, CV)
    feasible = np.flatnonzero(CV == 0)
    rule = SelectRule.KNEE if selection is None else selection.rule
    bound = None if selection is None else selection.bound
    if not feasible.size:
        return Choice(fuzzy.index, fuzzy.membership, False, "no feasible member to select")
    if rule is SelectRule.KNEE:
        return Choice(fuzzy.index, fuzzy.membership, True, "the fuzzy knee")
    time, jerk = F[feasible, 0], F[feasible, 1]
    fastest = int(feasible[np.lexsort((jerk, time))[0]])
    if rule is SelectRule.FASTEST:
        return Choice(fastest, fuzzy.membership, True, "the fastest member")
    assert bound is not None  # a Selection with a budget always has one
    # A budget on one objective (column), the other minimised; ties go to the budgeted one.
    column = 0 if rule is SelectRule.TIME else 1
    symbol, unit = ("T", "s") if column == 0 else ("S2", "rad/s^3")
    budget = f"{symbol} <= {bound:g} {unit}"
    within = feasible[F[feasible, column] <= bound]
    if not within.size:
        # The nearest to the budget: the member lowest in the budgeted objective.
        nearest = int(feasible[np.lexsort((F[feasible, 1 - column], F[feasible, column]))[0]])
        word = "fastest" if column == 0 else "smoothest"
        message = (
            f"no feasible member within {budget}; the {word} "
            f"({symbol} = {F[nearest, column]:.4g} {unit}) is selected"
        )
        return Choice(nearest, fuzzy.membership, False, message)
    best = int(within[np.lexsort((F[within, column], F[within, 1 - column]))[0]])
    word = "smoothest" if column == 0 else "fastest"
    return Choice(best, fuzzy.membership, True, f"the {word} member within {budget}")
