"""Configuration: frozen dataclasses, validated when they are made.

Units are SI with angles in radians. Per-joint quantities are ``(dof,)`` arrays.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ._validation import (
    as_float_array,
    check_bool,
    check_choice,
    check_int,
    check_number,
    per_joint,
)
from .errors import InvalidInput

VirtualPoints = Literal["free", "midpoint"]
RefineMode = Literal["none", "selected", "all"]
RefineMembers = Literal["selected", "all"]
EpsilonForm = Literal["time", "jerk"]


@dataclass(frozen=True)
class Limits:
    """Kinematic limits per joint.

    Parameters
    ----------
    velocity, acceleration, jerk : (dof,) array_like
        Symmetric bounds on ``|q'|`` (rad/s), ``|q''|`` (rad/s^2) and ``|q'''|`` (rad/s^3).
        Strictly positive and finite.
    position : (dof,) or (dof, 2) array_like, optional
        ``|q| <= position`` or ``position[:, 0] <= q <= position[:, 1]`` (rad; ``inf`` for an
        unbounded side, such as a continuous joint's). ``None`` means
        "the robot's joint limits" and is filled in by the planner.
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    position: np.ndarray | None = None

    def __post_init__(self) -> None:
        vel = per_joint("limits.velocity", self.velocity, None)
        dof = vel.shape[0]
        object.__setattr__(self, "velocity", vel)
        object.__setattr__(
            self, "acceleration", per_joint("limits.acceleration", self.acceleration, dof)
        )
        object.__setattr__(self, "jerk", per_joint("limits.jerk", self.jerk, dof))
        if self.position is not None:
            object.__setattr__(self, "position", _position_bounds(self.position, dof))

    @property
    def dof(self) -> int:
        return int(self.velocity.shape[0])

    def bands(self) -> tuple[np.ndarray, np.ndarray]:
        """``(4, dof)`` lower and upper bands: position bounds (unbounded when ``position`` is
        ``None``), then ``-/+`` velocity, acceleration and jerk limits (what
        :func:`hybridplan.trajectory.limits.limit_check` takes)."""
        if self.position is None:
            low, high = np.full(self.dof, -np.inf), np.full(self.dof, np.inf)
        else:
            low, high = self.position[:, 0], self.position[:, 1]
        upper = np.stack([high, self.velocity, self.acceleration, self.jerk])
        lower = np.stack([low, -self.velocity, -self.acceleration, -self.jerk])
        return lower, upper

    def with_position(self, position: np.ndarray | None) -> Limits:
        """A copy with ``position`` set (used to fill in the robot's joint limits)."""
        return Limits(self.velocity, self.acceleration, self.jerk, position)

    @classmethod
    def from_degrees(
        cls,
        velocity: object,
        acceleration: object,
        jerk: object,
        position: object | None = None,
    ) -> Limits:
        """Build limits from degree-based values (deg/s, deg/s^2, deg/s^3, deg)."""
        rad = np.deg2rad
        return cls(
            rad(np.asarray(velocity, float)),
            rad(np.asarray(acceleration, float)),
            rad(np.asarray(jerk, float)),
            None if position is None else rad(np.asarray(position, float)),
        )


def _position_bounds(value: object, dof: int) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"limits.position must be numbers, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(dof, float(arr))
    # An infinite bound leaves a joint unbounded on that side (a continuous joint's angle).
    if arr.shape == (dof,):
        arr = as_float_array("limits.position", arr, (dof,), positive=True, finite=False)
        arr = np.stack([-arr, arr], axis=1)
    if arr.shape != (dof, 2):
        raise InvalidInput(
            f"limits.position must be a scalar, ({dof},) or ({dof}, 2) but has shape {arr.shape}"
        )
    arr = as_float_array("limits.position", arr, (dof, 2), finite=False)
    if np.any(np.isnan(arr)):
        raise InvalidInput(f"limits.position must be numbers or +/-inf, got {arr.tolist()}")
    bad = np.flatnonzero(arr[:, 0] >= arr[:, 1])
    if bad.size:
        j = int(bad[0])
        raise InvalidInput(
            f"limits.position for joint {j} must have lower < upper, got [{arr[j, 0]}, {arr[j, 1]}]"
        )
    return arr


@dataclass(frozen=True)
class BoundaryConditions:
    """Velocity, acceleration and jerk at the start and end of the motion, ``(dof,)`` each.

    ``None`` (the default) means zero, as in the paper.
    """

    start_velocity: np.ndarray | None = None
    start_acceleration: np.ndarray | None = None
    start_jerk: np.ndarray | None = None
    end_velocity: np.ndarray | None = None
    end_acceleration: np.ndarray | None = None
    end_jerk: np.ndarray | None = None

    def as_array(self, dof: int) -> np.ndarray:
        """``(2, 3, dof)``: [start, end] x [velocity, acceleration, jerk] in SI units."""
        out = np.zeros((2, 3, dof))
        names = (
            ("start_velocity", "start_acceleration", "start_jerk"),
            ("end_velocity", "end_acceleration", "end_jerk"),
        )
        for side, row in enumerate(names):
            for order, name in enumerate(row):
                value = getattr(self, name)
                if value is not None:
                    out[side, order] = per_joint(f"boundary.{name}", value, dof, positive=False)
        return out


# What a run may ask for. The swarm's batches, and the dominance matrix of the repository
# with the swarm and its time-scaled copies ((repository + 2 size)^2 entries), grow with these;
# beyond them a run would exhaust the memory of an ordinary machine rather than answer.
MAX_SWARM_SIZE = 5_000
MAX_REPOSITORY = 2_000
MAX_ITERATIONS = 100_000
MAX_GRID_DIVISIONS = 1_000
MAX_FILL_GAPS = 1_000
MAX_ROUNDS = 1_000
MAX_IPOPT_ITERATIONS = 100_000
MAX_WORKERS = 1_024
# numpy's generators take any non-negative integer; beyond 64 bits a seed is not a setting.
MAX_SEED = 2**64 - 1
# The certificate refines an interval until the arm moves less than this between its ends;
# the work near the closest approach grows as the resolution shrinks (1e-9 m made a 10-particle
# swarm's final certificate take minutes), and a tenth of a millimetre is finer than any link
# box models its link.
MIN_COLLISION_RESOLUTION = 1e-4
# Interval bounds (s): a microsecond to eleven days; far beyond them the boundary systems and
# the jerk integral overflow (checked at the corners of [1e-6, 1e6]^n).
MIN_INTERVAL = 1e-6
MAX_INTERVAL = 1e6

# The sigmoid inertia of eq. (15): w(0) = 0.6 and w(max_iter) = 0.1.
_SIGMOID_C1 = 2.0 * math.log(3.0)
_SIGMOID_C2 = -math.log(2.0 / 3.0)


# A swarm gives up no earlier than this many iterations (a tiny budget runs to its end).
MIN_GIVE_UP = 5


# How a full repository sheds members (:attr:`SwarmConfig.trim`).
TRIMS = ("hypervolume", "grid")


@dataclass(frozen=True)
class SwarmConfig:
    """CMOPSO settings; the defaults are the paper's (section 5.1).

    ``cognitive`` and ``social`` weight the personal-best and leader terms of the velocity update;
    ``inertia_c1``/``inertia_c2`` are the sigmoid coefficients of eq. (15). ``mutation_rate`` sets
    how fast the mutation probability ``(1 - iter/(iterations-1)) ** (1/mutation_rate)`` decays.
    ``time_scaling`` (not in the paper) also offers the repository each particle rescaled in time
    onto the boundary of its kinematic limits, which costs no evaluation and brings the front's
    fast end much closer to the true minimum time. ``fast_leaders`` (not in the paper): this
    share of the particles (the first ones) follows the repository's fastest feasible member
    instead of a leader drawn from the grid, which the grid's crowding pressure would seldom
    pick; on the paper benchmark (5 seeds) the swarm's minimum time came from 1.10 % to 0.11 %
    above the family's exact minimum and its hypervolume from 0.9937 to 0.9962 of the exact
    front's. ``trim`` (how a full repository sheds members): ``"hypervolume"`` (not in the
    paper) drops, one at a time, the feasible member whose exclusive hypervolume is least
    (:func:`hybridplan.optimize.pareto.hypervolume_trim`; the front's two ends stay);
    ``"grid"`` is the paper's roulette over crowded grid cells, which is also used while no
    member is feasible. On the paper benchmark (5 seeds) the hypervolume went from 0.9962 to
    0.9996 of the exact front's, the minimum time from 0.11 % to 0.04 % above the exact
    minimum. :meth:`plain`
    (``time_scaling=False, fast_leaders=0.0, trim="grid"``) is the paper's plain CMOPSO.

    ``give_up`` (not in the paper): once this share of the iterations, and at least
    :data:`MIN_GIVE_UP` of them, has run with no feasible member in the repository, the swarm
    stops and the plan says what would help (:class:`hybridplan.Diagnosis`); ``1.0`` always
    runs every iteration. On the paper's scenes the repository holds a feasible member after at
    most 3 of 50 iterations, so the default 0.2 (10 iterations) gives a solvable scene ample
    time and a blocked one a fast answer.

    ``size`` is at most :data:`MAX_SWARM_SIZE` (5,000) and ``repository`` at most
    :data:`MAX_REPOSITORY` (2,000): the dominance matrix of every iteration grows with the square
    of their sum.
    """

    size: int = 100
    repository: int = 100
    iterations: int = 50
    grid_divisions: int = 7
    grid_inflation: float = 0.1
    mutation_rate: float = 0.2
    leader_pressure: float = 2.0
    deletion_pressure: float = 2.0
    cognitive: float = 1.0
    social: float = 2.0
    inertia_c1: float = _SIGMOID_C1
    inertia_c2: float = _SIGMOID_C2
    time_scaling: bool = True
    give_up: float = 0.2
    fast_leaders: float = 0.2
    trim: str = "hypervolume"

    def __post_init__(self) -> None:
        check_bool("swarm.time_scaling", self.time_scaling)
        check_choice("swarm.trim", self.trim, TRIMS)
        check_number("swarm.fast_leaders", self.fast_leaders, 0.0, 1.0)
        check_number("swarm.give_up", self.give_up, 0.0, 1.0, above=True)
        for name, high in (
            ("size", MAX_SWARM_SIZE),
            ("repository", MAX_REPOSITORY),
            ("iterations", MAX_ITERATIONS),
            ("grid_divisions", MAX_GRID_DIVISIONS),
        ):
            check_int(f"swarm.{name}", getattr(self, name), 1, high)
        check_number("swarm.mutation_rate", self.mutation_rate, 0.0, 1.0, above=True)
        for name in (
            "grid_inflation",
            "leader_pressure",
            "deletion_pressure",
            "cognitive",
            "social",
        ):
            check_number(f"swarm.{name}", getattr(self, name), 0.0)
        for name in ("inertia_c1", "inertia_c2"):
            check_number(f"swarm.{name}", getattr(self, name))

    @classmethod
    def plain(cls, **settings: object) -> SwarmConfig:
        """The paper's plain CMOPSO: no time-scaled copies, no fast leaders, the grid's
        trimming; ``settings`` set any other field (or override these)."""
        paper = {"time_scaling": False, "fast_leaders": 0.0, "trim": "grid"}
        return cls(**{**paper, **settings})  # type: ignore[arg-type]

    @property
    def give_up_iteration(self) -> int:
        """The iteration after which a swarm with no feasible member stops."""
        return max(MIN_GIVE_UP, math.ceil(self.give_up * self.iterations))

    def inertia(self, iteration: int) -> float:
        """Eq. (15) with ``iteration`` counted from 0."""
        x = (self.inertia_c1 + self.inertia_c2) * iteration / self.iterations - self.inertia_c2
        return 1.0 / (1.0 + math.exp(x))


@dataclass(frozen=True)
class RefineConfig:
    """The Ipopt refinement of archive members (:mod:`hybridplan.optimize.refine`); with
    obstacles, its rounds on linearised distances are solved by CasADi's SQP instead.

    Parameters
    ----------
    members : {"all", "selected"}
        Refine every member of the swarm's front, or only the one the fuzzy selection picks.
    budget : {"time", "jerk"}
        The epsilon-constraint form: ``"time"`` minimises the jerk objective S2 within the
        member's duration (``S1 <= T_m``); ``"jerk"`` minimises the duration within the member's
        jerk (``S2 <= J_m``).
    anchors : bool
        With ``members="all"``, also solve for the fastest trajectory (from the fastest member;
        with obstacles from each of the five fastest, as the minimum time then has local minima)
        and for the smoothest one (from the smoothest member) and add them to the front: the
        two ends no epsilon-constraint of an existing member can reach.
    fill_gaps : int
        With ``members="all"``, after the members and anchors: this many extra solves, each at
        the middle duration of the front's widest gap (by the area it leaves uncovered, the
        hypervolume it costs), whose results join the front.
    max_rounds : int
        Exchange rounds per solve: the limits are imposed at the critical points of the current
        iterate, which are found again after each Ipopt solve until the exact check passes.
    max_iterations : int
        Ipopt (or SQP) iterations per round.
    tolerance : float
        Ipopt's convergence tolerance ``tol``; the SQP's primal and dual tolerances and its
        QPs' feasibility tolerance.
    """

    members: RefineMembers = "all"
    budget: EpsilonForm = "time"
    anchors: bool = True
    fill_gaps: int = 10
    max_rounds: int = 10
    max_iterations: int = 300
    tolerance: float = 1e-10

    def __post_init__(self) -> None:
        check_choice("refine members", self.members, ("all", "selected"))
        check_choice("refine budget", self.budget, ("time", "jerk"))
        check_bool("refine anchors", self.anchors)
        check_int("refine fill_gaps", self.fill_gaps, 0, MAX_FILL_GAPS)
        check_int("refine max_rounds", self.max_rounds, 1, MAX_ROUNDS)
        check_int("refine max_iterations", self.max_iterations, 1, MAX_IPOPT_ITERATIONS)
        check_number("refine tolerance", self.tolerance, 0.0, 1.0, above=True)
        if self.tolerance == 1.0:
            raise InvalidInput(f"refine tolerance must be in (0, 1), got {self.tolerance!r}")


MAX_SHAPE_STEPS = 5_000
MAX_SHAPE_POINTS = 1_000


@dataclass(frozen=True)
class ShapeConfig:
    """Shape freedom (:mod:`hybridplan.optimize.shape`): the motion's shape between via-points
    becomes a decision variable, beside the paper family's timing.

    The richer family is the jerk-step family
    (:class:`hybridplan.trajectory.steps.JerkStepTrajectory`): piecewise-constant jerk on steps
    that are fixed fractions of each segment between two via-points, the segment durations and
    the whole shape free; docs/method.md says why.

    Parameters
    ----------
    steps : int
        Steps over the whole motion, shared among the segments in proportion to their durations
        in the paper family's fastest member (at least 3 in the first and last segment, 1 in the
        others). More steps come closer to the physical limit and cost more per solve.
    points : int
        Jerk-minimising solves at time budgets spread evenly between the richer family's
        minimum time and the paper front's longest duration (the minimum-time solve comes on
        top).
    tolerance : float or (n - 2,) or (n - 2, dof) array_like
        Half-width (rad) of the box each intermediate via-point may be passed in instead of
        exactly: one number for all, one per via-point, or one per via-point and joint. The
        first and last via-points are always met exactly. Zero (the default) meets every one.
    """

    steps: int = 90
    points: int = 12
    tolerance: float | tuple = 0.0

    def __post_init__(self) -> None:
        check_int("shape steps", self.steps, 3, MAX_SHAPE_STEPS)
        check_int("shape points", self.points, 0, MAX_SHAPE_POINTS)
        tol = np.asarray(self.tolerance, dtype=float) if _is_numeric(self.tolerance) else None
        if tol is None or tol.ndim > 2 or not np.all(np.isfinite(tol)) or np.any(tol < 0):
            raise InvalidInput(
                "shape tolerance must be a number >= 0 (rad) or an array of them, one per "
                f"intermediate via-point (and joint), got {self.tolerance!r}"
            )
        # Kept as numbers or tuples, so that configurations compare and hash by value.
        object.__setattr__(
            self,
            "tolerance",
            float(tol)
            if tol.ndim == 0
            else tuple(map(tuple, tol.tolist()))
            if tol.ndim == 2
            else tuple(tol.tolist()),
        )

    def tolerance_box(self, n: int, dof: int) -> np.ndarray:
        """``(n, dof)`` half-widths for ``n`` via-points of ``dof`` joints (zero rows at both
        ends), or :class:`InvalidInput` when :attr:`tolerance` has another shape."""
        tol = np.asarray(self.tolerance, dtype=float)
        inner = n - 2
        if tol.ndim == 1 and tol.shape == (inner,):
            tol = tol[:, None]
        elif tol.ndim == 2 and tol.shape != (inner, dof):
            tol = None  # type: ignore[assignment]
        elif tol.ndim == 1:
            tol = None  # type: ignore[assignment]
        if tol is None:
            raise InvalidInput(
                f"shape tolerance must be one number, {inner} numbers (one per intermediate "
                f"via-point) or a ({inner}, {dof}) array, got shape "
                f"{np.shape(self.tolerance)}"
            )
        box = np.zeros((n, dof))
        box[1:-1] = np.broadcast_to(tol, (inner, dof))
        return box


def _is_numeric(value: object) -> bool:
    if isinstance(value, (bool, str)):
        return False
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def check_interval_bounds(value: object) -> tuple[float, float]:
    """``(low, high)`` in seconds with ``MIN_INTERVAL <= low < high <= MAX_INTERVAL``, or
    :class:`InvalidInput`."""
    try:
        bounds = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        bounds = np.array([np.nan])
    if bounds.shape != (2,) or not np.all(np.isfinite(bounds)):
        raise InvalidInput(
            f"interval_bounds must be two finite numbers (low, high) in seconds, got {value!r}"
        )
    low, high = float(bounds[0]), float(bounds[1])
    if low <= 0 or low >= high:
        raise InvalidInput(
            f"interval_bounds must satisfy 0 < low < high (seconds), got ({low}, {high})"
        )
    if low < MIN_INTERVAL or high > MAX_INTERVAL:
        raise InvalidInput(
            f"interval_bounds must lie within [{MIN_INTERVAL:g}, {MAX_INTERVAL:g}] s, got "
            f"({low:g}, {high:g})"
        )
    return low, high


class SelectRule(enum.Enum):
    """Which member of the front a plan selects (:class:`Selection`)."""

    KNEE = "knee"
    """The fuzzy compromise of the paper's eqs. (18)-(19): the largest Z-type membership."""
    FASTEST = "fastest"
    """The shortest feasible duration (the smoothest of equally fast ones)."""
    TIME = "time"
    """The smoothest feasible member within a duration budget (s)."""
    JERK = "jerk"
    """The fastest feasible member within a jerk budget (S2, rad/s^3)."""


@dataclass(frozen=True)
class Selection:
    """The selection rule of a plan: ``Selection()`` (the knee), ``Selection(SelectRule.FASTEST)``,
    ``Selection(SelectRule.TIME, 9.5)`` (T <= 9.5 s, smoothest), ``Selection(SelectRule.JERK,
    2.0)`` (S2 <= 2 rad/s^3, fastest). :meth:`parse` reads the command line's form
    (``"knee"``, ``"fastest"``, ``"time<=9.5"``, ``"jerk<=2"``; seconds and rad/s^3).

    When no feasible member meets a budget, the plan selects the feasible member nearest to it
    (the fastest for a time budget, the smoothest for a jerk budget) and says so
    (``PlanResult.selection_met`` is false).
    """

    rule: SelectRule = SelectRule.KNEE
    bound: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.rule, SelectRule):
            raise InvalidInput(f"Selection.rule must be a SelectRule, got {self.rule!r}")
        if self.rule in (SelectRule.TIME, SelectRule.JERK):
            unit = "seconds" if self.rule is SelectRule.TIME else "rad/s^3"
            if self.bound is None:
                raise InvalidInput(f"a {self.rule.value} budget needs a bound ({unit}), got None")
            value = check_number(
                f"{self.rule.value} budget", self.bound, 0.0, above=True, unit=unit
            )
            object.__setattr__(self, "bound", value)
        elif self.bound is not None:
            raise InvalidInput(f"the {self.rule.value} rule takes no bound, got {self.bound!r}")

    @classmethod
    def parse(cls, text: str) -> Selection:
        """``"knee"``, ``"fastest"``, ``"time<=T"`` (s) or ``"jerk<=J"`` (rad/s^3)."""
        if not isinstance(text, str):
            raise InvalidInput(f"a selection is a string such as 'knee', got {text!r}")
        form = text.replace(" ", "")
        for rule in (SelectRule.KNEE, SelectRule.FASTEST):
            if form == rule.value:
                return cls(rule)
        for rule in (SelectRule.TIME, SelectRule.JERK):
            prefix = f"{rule.value}<="
            if form.startswith(prefix):
                try:
                    bound = float(form[len(prefix) :])
                except ValueError:
                    bound = math.nan
                if not math.isfinite(bound):
                    raise InvalidInput(
                        f"selection {text!r}: expected a number after {prefix!r}, such as "
                        f"'{prefix}9.5'"
                    )
                return cls(rule, bound)
        raise InvalidInput(
            f"selection {text!r}: expected 'knee', 'fastest', 'time<=T' (s) or 'jerk<=J' (rad/s^3)"
        )

    def __str__(self) -> str:
        if self.bound is None:
            return self.rule.value
        return f"{self.rule.value}<={self.bound:g}"


@dataclass(frozen=True)
class PlannerConfig:
    """Everything :func:`hybridplan.plan` needs besides the task itself.

    Parameters
    ----------
    swarm : SwarmConfig
    seed : int
        Seeds the one ``numpy.random.Generator`` every random draw comes from; ``0 <= seed <
        2**64``.
    interval_bounds : (low, high)
        Bounds on every time interval (s), ``0 < low < high``.
    virtual_points : {"free", "midpoint"}
        ``"free"``: the intervals to and from the two virtual points are decision variables
        (``n + 1`` of them for ``n`` via-points); ``"midpoint"``: the virtual points sit in the
        middle of the first and last real interval (``n - 1`` variables).
    refine : {"none", "selected", "all"} or RefineConfig
        Ipopt refinement of archive members (the hybrid stage): off, the selected member only, or
        every member; a :class:`RefineConfig` sets the solver options too.
    margin : float
        Required certified clearance between the arm and every obstacle (m), default 0.
    collision_resolution : float
        Largest motion (m) of any point of the arm between two collision samples where the
        certificate is still inconclusive; reported clearances are within half of it, and
        within 1 mm where they are below the margin plus 1 cm
        (:attr:`TrajectoryProblem.fine <hybridplan.optimize.problem.TrajectoryProblem.fine>`).
        At least :data:`MIN_COLLISION_RESOLUTION` (0.1 mm).
    self_collision : bool
        Also keep non-neighbouring link boxes apart (off by default, as in the paper). The
        clearance then certifies the obstacle distance and half of the self distance.
    shape : ShapeConfig, optional
        Shape freedom on top of the paper family (``None``, the default: the paper family
        only, bit for bit). The plan then also returns the richer family's front
        (``PlanResult.shape``) and selects from both.
    select : Selection or str
        Which member the plan selects (and ``refine="selected"`` refines): the fuzzy knee by
        default, the fastest, or the best within a time or jerk budget (:class:`Selection`;
        a string as :meth:`Selection.parse` reads).
    workers : int, optional
        Worker processes started for the run (``None``, the default: this process). The
        swarm's batches are split in contiguous chunks, one per worker, and each member's
        refinement solve (and each anchor) is one call; the random draws stay in this process
        and the gap fillers run here, so the front is the same as serial for the same seed.
        Worth it when an evaluation is slow (obstacles: about 1 ms per candidate) and for
        ``refine="all"``; the obstacle-free swarm is too fast to gain. An executor or a Dask
        client the caller owns is passed to :func:`hybridplan.plan` instead (it is a running
        resource, not a setting). See ``docs/parallel.md``.
    """

    swarm: SwarmConfig = field(default_factory=SwarmConfig)
    seed: int = 0
    interval_bounds: tuple[float, float] = (0.05, 5.0)
    virtual_points: VirtualPoints = "free"
    refine: RefineMode | RefineConfig = "none"
    margin: float = 0.0
    collision_resolution: float = 0.02
    self_collision: bool = False
    shape: ShapeConfig | None = None
    workers: int | None = None
    select: Selection | str = field(default_factory=Selection)

    def __post_init__(self) -> None:
        if isinstance(self.select, str):
            object.__setattr__(self, "select", Selection.parse(self.select))
        if not isinstance(self.select, Selection):
            raise InvalidInput(
                f"select must be a Selection or a string such as 'fastest', got {self.select!r}"
            )
        if self.workers is not None:
            try:
                check_int("workers", self.workers, 1, MAX_WORKERS)
            except InvalidInput:
                raise InvalidInput(
                    f"workers must be None or a number of worker processes >= 1 (at most "
                    f"{MAX_WORKERS}), got {self.workers!r}"
                ) from None
        check_number("margin", self.margin, 0.0, unit="metres")
        check_number(
            "collision_resolution",
            self.collision_resolution,
            MIN_COLLISION_RESOLUTION,
            unit="metres",
        )
        check_bool("self_collision", self.self_collision)
        if self.shape is not None and not isinstance(self.shape, ShapeConfig):
            raise InvalidInput(
                f"shape must be None or a ShapeConfig, got {type(self.shape).__name__}"
            )
        if not isinstance(self.swarm, SwarmConfig):
            raise InvalidInput(f"swarm must be a SwarmConfig, got {type(self.swarm).__name__}")
        check_int("seed", self.seed, 0, MAX_SEED)
        object.__setattr__(self, "interval_bounds", check_interval_bounds(self.interval_bounds))
        check_choice("virtual_points", self.virtual_points, ("free", "midpoint"))
        if not isinstance(self.refine, RefineConfig) and self.refine not in (
            "none",
            "selected",
            "all",
        ):
            raise InvalidInput(
                f"refine must be 'none', 'selected', 'all' or a RefineConfig, got {self.refine!r}"
            )

    @property
    def selection(self) -> Selection:
        """:attr:`select` as a :class:`Selection` (a string is parsed when the config is
        made)."""
        assert isinstance(self.select, Selection)  # __post_init__ parses a string
        return self.select

    @property
    def refinement(self) -> RefineConfig | None:
        """:attr:`refine` as a :class:`RefineConfig`, ``None`` when it is ``"none"``."""
        if isinstance(self.refine, RefineConfig):
            return self.refine
        return None if self.refine == "none" else RefineConfig(members=self.refine)
