"""What a refinement solve returns: one exchange-loop solve, and the record of a refinement.

Outcomes are values a program can test: :class:`SolveOutcome` says how the exchange loop
ended, :class:`RefineReason` why a result was kept or not, :class:`SolveKind` what the solve
was for. The messages beside them are for people.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..problem import Evaluation

Objective = Literal["time", "jerk"]


class SolveKind(enum.Enum):
    """What a refinement solve was for."""

    MEMBER = "member"
    """Polish a member of the swarm's front (it is replaced if the result is better)."""
    ANCHOR = "anchor"
    """One objective alone from the fastest or smoothest member: a new end of the front."""
    GAP = "gap"
    """A new member at the middle duration of the front's widest gap."""


class SolveOutcome(enum.Enum):
    """How the exchange loop of one solve ended."""

    CONVERGED = "converged"
    """The exact check passed: the candidate satisfies every limit and the margin. With
    obstacles, Ipopt's last solve also ended inside the trust region: a stationary point of its
    round's NLP."""
    NO_USABLE_POINT = "no usable point"
    """Ipopt returned a non-finite point; the start is returned."""
    SOLVER_FAILED = "solver failed"
    """Ipopt failed (not even an acceptable level) and the exact check did not pass."""
    ROUNDS_EXHAUSTED = "rounds exhausted"
    """The exact check still failed after ``RefineConfig.max_rounds`` rounds."""
    STALLED = "stalled"
    """With obstacles: the last accepted iterate passes the exact check, but the rounds ran out
    or the trust region shrank to nothing before a solve ended inside it."""


class RefineReason(enum.Enum):
    """Why a refinement record kept what it kept."""

    IMPROVED = "improved"
    """The result replaced its member: it weakly dominates it (or violates less)."""
    ADDED = "added"
    """An anchor or a gap filler passed the exact check and joined the front."""
    ALREADY_OPTIMAL = "already optimal"
    """The result equals the member to the solver's tolerance, or (with obstacles) Ipopt found
    no descent direction from it for the round's working sets: the member is kept. (A later
    solve with other working sets may still improve it.)"""
    NO_BETTER_STEP = "no better step"
    """With obstacles: no step the exact check finds better was found before the trust region
    shrank to nothing or the rounds ran out; the member is kept, not shown optimal."""
    NOT_DOMINATING = "not dominating"
    """The result is feasible but does not weakly dominate the member, which is kept."""
    INFEASIBLE_RESULT = "infeasible result"
    """The result violates a limit or the margin: nothing changed."""
    NOT_LESS_VIOLATING = "not less violating"
    """The member was infeasible and the result violates the constraints no less."""


@dataclass(frozen=True)
class Solution:
    """One exchange-loop solve: the candidate ``intervals``, its exact ``evaluation`` (one row)
    and how it went (``outcome``; ``status`` is the return status of the last round's solver:
    Ipopt's, or the SQP's on a linearised round)."""

    intervals: np.ndarray
    evaluation: Evaluation
    outcome: SolveOutcome
    status: str
    iterations: int
    rounds: int
    message: str

    @property
    def feasible(self) -> bool:
        """Whether the exact check passed (:attr:`SolveOutcome.CONVERGED`, or
        :attr:`SolveOutcome.STALLED` with obstacles)."""
        return self.outcome in (SolveOutcome.CONVERGED, SolveOutcome.STALLED)


@dataclass(frozen=True)
class Refinement:
    """The outcome of one refinement solve.

    ``kind`` says what the solve was for. ``intervals`` ``(n_h,)`` s is the member it returns:
    the result when ``accepted``, else the member it started from. ``before``/``after`` ``(2,)``
    are the objectives (s, rad/s^3) of the start and of ``intervals``,
    ``violation_before``/``violation_after`` their exact constraint violations (equal when the
    result was not accepted; ``reason`` says why not). Ipopt minimised ``minimised`` with
    the other objective at most ``bound`` (``inf``: unbounded). ``reason`` says why the result
    was kept or not, ``outcome`` how the exchange loop ended, ``status`` is the return
    status of the last round's solver (Ipopt or, on a linearised round, the SQP),
    ``iterations`` the solver iterations over all ``rounds``,
    ``message`` what happened in words, ``seconds`` the wall time.
    """

    kind: SolveKind
    intervals: np.ndarray
    before: np.ndarray
    after: np.ndarray
    violation_before: float
    violation_after: float
    accepted: bool
    reason: RefineReason
    minimised: Objective
    bound: float
    outcome: SolveOutcome
    status: str
    iterations: int
    rounds: int
    message: str
    seconds: float
