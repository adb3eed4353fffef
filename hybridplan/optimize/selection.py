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


def select(F: np.ndarray, CV: np.ndarray, selection: Selection) -> Choice:
    """The member of the front ``F`` ``(m, 2)`` (s, rad/s^3; violations ``CV`` ``(m,)``) that
    ``selection`` picks."""
    fuzzy = fuzzy_select(F, CV)
    feasible = np.flatnonzero(CV == 0)
    rule, bound = selection.rule, selection.bound
    if not feasible.size:
        return Choice(fuzzy.index, fuzzy.membership, False, "no feasible member to select")
    if rule is SelectRule.KNEE:
        return Choice(fuzzy.index, fuzzy.membership, True, "the fuzzy knee")
    time, jerk = F[feasible, 0], F[feasible, 1]
    fastest = int(feasible[np.lexsort((jerk, time))[0]])
    smoothest = int(feasible[np.lexsort((time, jerk))[0]])
    if rule is SelectRule.FASTEST:
        return Choice(fastest, fuzzy.membership, True, "the fastest member")
    assert bound is not None  # a Selection with a budget always has one
    if rule is SelectRule.TIME:
        within = feasible[time <= bound]
        if not within.size:
            message = (
                f"no feasible member within T <= {bound:g} s; the fastest "
                f"(T = {F[fastest, 0]:.4g} s) is selected"
            )
            return Choice(fastest, fuzzy.membership, False, message)
        best = int(within[np.lexsort((F[within, 0], F[within, 1]))[0]])
        return Choice(best, fuzzy.membership, True, f"the smoothest member within T <= {bound:g} s")
    within = feasible[jerk <= bound]
    if not within.size:
        message = (
            f"no feasible member within S2 <= {bound:g} rad/s^3; the smoothest "
            f"(S2 = {F[smoothest, 1]:.4g} rad/s^3) is selected"
        )
        return Choice(smoothest, fuzzy.membership, False, message)
    best = int(within[np.lexsort((F[within, 1], F[within, 0]))[0]])
    return Choice(
        best, fuzzy.membership, True, f"the fastest member within S2 <= {bound:g} rad/s^3"
    )
