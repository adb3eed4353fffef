"""Refinement of one member: a solve from it, kept only if it is at least as good.

A member with objectives ``(T_m, J_m)`` is polished by an epsilon-constraint solve over the
intervals ``h``: ``min S2 s.t. S1 <= T_m`` (budget ``"time"``) or ``min S1 s.t. S2 <= J_m``
(budget ``"jerk"``), within the interval bounds, the kinematic limits and the obstacle margin
(:class:`.exchange.ExchangeLoop`). A result is accepted only if the exact evaluation finds it
feasible (or less violating than its original) and weakly dominating the member it came from;
otherwise the member is kept and the record says why (:class:`.records.RefineReason`).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...config import EpsilonForm, RefineConfig
from ...errors import InvalidInput
from ..problem import TrajectoryProblem
from .exchange import ExchangeLoop
from .records import Objective, Refinement, RefineReason, Solution, SolveKind, SolveOutcome


class Refiner:
    """Ipopt solves on one :class:`TrajectoryProblem`; reuses the symbolic spline between calls.

    Parameters
    ----------
    problem : TrajectoryProblem
    config : RefineConfig, optional
    """

    def __init__(self, problem: TrajectoryProblem, config: RefineConfig | None = None) -> None:
        if not isinstance(problem, TrajectoryProblem):
            raise InvalidInput(f"problem must be a TrajectoryProblem, got {type(problem).__name__}")
        self.problem = problem
        self.config = RefineConfig() if config is None else config
        if not isinstance(self.config, RefineConfig):
            raise InvalidInput(f"config must be a RefineConfig, got {type(config).__name__}")
        self.exchange = ExchangeLoop(problem, self.config)

    def refine(self, h: object, budget: EpsilonForm | None = None) -> Refinement:
        """Refine one member ``h`` ``(n_h,)`` with the epsilon form ``budget`` (default: the
        configuration's). Never returns a worse member.

        A feasible member gets ``min S2 s.t. S1 <= T_m`` (``"time"``) or ``min S1 s.t.
        S2 <= J_m`` (``"jerk"``); an infeasible one gets the budgeted objective minimised without
        a bound (``min S1`` for ``"time"``: the fastest feasible trajectory near it), and is
        replaced if the result violates less.
        """
        start = time.perf_counter()
        budget = self.config.budget if budget is None else budget
        if budget not in ("time", "jerk"):
            raise InvalidInput(f"budget must be 'time' or 'jerk', got {budget!r}")
        h0 = self.exchange.member(h)
        first = self.problem.evaluate(h0[None])
        F0, cv0 = first.objectives[0], float(first.violation[0])
        if cv0 == 0:
            minimise: Objective = "jerk" if budget == "time" else "time"
            limit = F0[0] if budget == "time" else F0[1]
        else:
            # An infeasible member is dominated by any feasible result (Definition 2); the
            # nearest repair keeps its spirit: the budgeted objective is minimised instead.
            minimise, limit = ("time" if budget == "time" else "jerk"), math.inf
        sol = self.exchange.solve(h0, minimise, limit, first)
        F1, cv1 = sol.evaluation.objectives[0], float(sol.evaluation.violation[0])
        if cv0 == 0 and np.array_equal(sol.intervals, h0):
            # With obstacles, no step was accepted: stationary for the round's working sets if
            # Ipopt's last solve ended inside the trust region, else only not improved.
            better = False
            if sol.outcome is SolveOutcome.CONVERGED:
                reason = RefineReason.ALREADY_OPTIMAL
                why = "no descent direction from it for the round's working sets"
            else:
                reason, why = RefineReason.NO_BETTER_STEP, "no better step was found"
        elif cv0 == 0:
            better = cv1 == 0 and bool(np.all(F1 <= F0))
            if better:
                reason = RefineReason.IMPROVED
            elif cv1 > 0:
                reason, why = RefineReason.INFEASIBLE_RESULT, "the result is infeasible"
            elif np.allclose(F1, F0, rtol=1e-9, atol=0.0):
                reason = RefineReason.ALREADY_OPTIMAL
                why = "the member is already optimal to the solver's tolerance"
            else:
                reason = RefineReason.NOT_DOMINATING
                why = (
                    f"the result does not weakly dominate the member ((S1, S2) = "
                    f"({F1[0]:.7g}, {F1[1]:.7g}) vs ({F0[0]:.7g}, {F0[1]:.7g}))"
                )
        else:
            better = cv1 < cv0
            reason = RefineReason.IMPROVED if better else RefineReason.NOT_LESS_VIOLATING
            why = f"the result violates the constraints no less (cv {cv1:.3g} vs {cv0:.3g})"
        message = sol.message if better else f"kept the member: {why}; {sol.message}"
        return Refinement(
            kind=SolveKind.MEMBER,
            intervals=sol.intervals if better else h0,
            before=F0,
            after=F1 if better else F0,
            violation_before=cv0,
            violation_after=cv1 if better else cv0,
            accepted=better,
            reason=reason,
            minimised=minimise,
            bound=float(limit),
            outcome=sol.outcome,
            status=sol.status,
            iterations=sol.iterations,
            rounds=sol.rounds,
            message=message,
            seconds=time.perf_counter() - start,
        )

    def solve(self, h0: object, minimise: Objective, budget: float = math.inf) -> Solution:
        """Minimise ``"time"`` (S1) or ``"jerk"`` (S2) from ``h0``, the other objective at most
        ``budget`` (``inf``: no bound): :meth:`.exchange.ExchangeLoop.solve`."""
        return self.exchange.solve(h0, minimise, budget)
