"""TrajectoryProblem: the decision vector ``h`` to objectives and constraint violation, in batch."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from .._validation import as_float_array
from ..collision import CollisionChecker
from ..collision.certificate import FINE, Fine
from ..config import BoundaryConditions, Limits, VirtualPoints, check_interval_bounds
from ..errors import InvalidInput
from ..trajectory.limits import Extrema, extrema, limit_check
from ..trajectory.spline import Construction, ViaPointSpline, build_batch, n_intervals
from .pareto import Rivals

# Length scale of the collision penalty: 1 for touching the margin, +1 per 10 cm beyond it.
_COLLISION_SCALE = 0.1
# The least relative margin on a time scale: far above the time scale's proven error for an
# ordinary candidate (1e-13 to 1e-12 on the paper benchmark), far below anything a user could
# notice.
TIME_SCALE_MARGIN = 1e-9


def time_scale_margin(error: np.ndarray) -> np.ndarray:
    """The relative margin on a time scale with the proven relative error ``error``: 1e-9, or
    twice the error where that is larger (:attr:`Evaluation.time_scale_margin`)."""
    return np.maximum(TIME_SCALE_MARGIN, 2.0 * error)


def safe_time_scale(scale: np.ndarray, error: np.ndarray) -> np.ndarray:
    """The time scale ``scale`` raised by its :func:`time_scale_margin`
    (:attr:`Evaluation.safe_time_scale`)."""
    return scale * (1.0 + time_scale_margin(error))


def collision_term(clearance: np.ndarray, margin: float) -> np.ndarray:
    """``lambda(d)`` of eq. (2): 0 when the certified clearance exceeds the margin, else
    ``1 + (margin - clearance) / 0.1 m``, so deeper collisions rank as more infeasible."""
    return np.where(clearance > margin, 0.0, 1.0 + (margin - clearance) / _COLLISION_SCALE)


@dataclass(frozen=True)
class Evaluation:
    """Objectives and constraint violation of a batch of candidates.

    Attributes
    ----------
    objectives : (m, 2)
        ``(S1, S2)``: duration (s) and summed RMS jerk (rad/s^3).
    violation : (m,)
        ``cv`` of eq. (2) with fixed scales: the sum over joints and derivative orders of the
        excess over the limit divided by the half-width of the allowed band (the limit itself for
        velocity, acceleration and jerk), plus :attr:`collision`. ``0`` means feasible. Where
        :attr:`certified` is False, the limits' part alone (positive): a lower bound.
    excess : (m, 4, dof)
        The scaled excess per derivative order (position, velocity, acceleration, jerk) and joint.
    time_scale : (m,)
        The smallest factor on every interval that meets the velocity, acceleration and jerk
        limits exactly (``< 1``: the candidate could run faster; ``inf``: it leaves the position
        limits, which no time scaling repairs). See
        :func:`hybridplan.trajectory.limits.limit_check`.
    time_scale_error : (m,)
        A proven bound on the relative error of ``time_scale`` (the extrema's rounding).
    clearance : (m,)
        Certified minimum distance (m) between the arm and the obstacles over the whole motion
        (``inf`` without obstacles), refined only as far as needed to decide the margin.
    collision : (m,)
        The collision term ``lambda(d)`` of eq. (2) included in ``violation``: 0 when the
        certified clearance exceeds the margin, else ``1 + (margin - clearance) / 0.1 m``.
    certified : (m,) bool
        Whether the clearance was certified. A swarm's candidate that leaves its limits and,
        with its time-scaled copy, loses to its rivals whatever its clearance
        (:meth:`TrajectoryProblem.evaluate` with ``rivals``) is not: its ``clearance`` and
        ``collision`` are NaN.
    """

    objectives: np.ndarray
    violation: np.ndarray
    excess: np.ndarray
    time_scale: np.ndarray
    time_scale_error: np.ndarray
    clearance: np.ndarray
    collision: np.ndarray
    certified: np.ndarray

    @property
    def feasible(self) -> np.ndarray:
        return self.violation == 0.0

    @property
    def time_scale_margin(self) -> np.ndarray:
        """``(m,)``: the relative margin on :attr:`time_scale` that keeps a candidate so scaled
        inside its limits despite rounding: ``1e-9``, or twice the proven error of the time
        scale where that is larger."""
        return time_scale_margin(self.time_scale_error)

    @property
    def safe_time_scale(self) -> np.ndarray:
        """``(m,)``: :attr:`time_scale` raised by :attr:`time_scale_margin`."""
        return safe_time_scale(self.time_scale, self.time_scale_error)

    def take(self, index: np.ndarray) -> Evaluation:
        """The evaluation of the candidates ``index`` (indices or a boolean mask), in that order."""
        return Evaluation(*(getattr(self, f.name)[index] for f in fields(self)))

    @staticmethod
    def concatenate(parts: Sequence[Evaluation]) -> Evaluation:
        """The evaluations of consecutive batches as one, rows in the order given."""
        if not parts:
            raise InvalidInput("concatenate needs at least one Evaluation")
        return Evaluation(
            *(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Evaluation))
        )


class TrajectoryProblem:
    """The bi-objective problem of eq. (1) for fixed via-points and limits.

    Parameters
    ----------
    via : (n, dof) array_like
        Via-points in radians, ``n >= 2``.
    limits : Limits
        With ``position`` set (the planner fills it from the robot when it is ``None``).
    interval_bounds : (low, high)
        Bounds on every decision interval in seconds.
    virtual_points : {"free", "midpoint"}
    boundary : BoundaryConditions, optional
    collision : CollisionChecker, optional
        Obstacles to avoid; their term ``lambda(d)`` of eq. (2) joins the violation.
    margin : float
        Required certified clearance (m); ``lambda`` is positive when the clearance is ``<=``
        the margin.

    Attributes
    ----------
    fine : Fine
        What the certificates of this problem resolve to near the margin
        (:class:`hybridplan.collision.certificate.Fine`): within 1 mm of the true clearance
        wherever that is below the margin plus 1 cm.
    """

    def __init__(
        self,
        via: object,
        limits: Limits,
        interval_bounds: tuple[float, float] = (0.05, 5.0),
        virtual_points: VirtualPoints = "free",
        boundary: BoundaryConditions | None = None,
        collision: CollisionChecker | None = None,
        margin: float = 0.0,
    ) -> None:
        via_arr = as_float_array("via", via, (None, None))
        if via_arr.shape[0] < 2:
            raise InvalidInput(
                f"via needs at least 2 via-points (rows of shape (n, dof)), got {via_arr.shape[0]}"
            )
        if not isinstance(limits, Limits):
            raise InvalidInput(f"limits must be a hybridplan.Limits, got {type(limits).__name__}")
        dof = via_arr.shape[1]
        if limits.dof != dof:
            raise InvalidInput(
                f"limits are given for {limits.dof} joints but via has shape {via_arr.shape} "
                f"({dof} joints)"
            )
        if limits.position is None:
            raise InvalidInput("limits.position must be set (the planner fills it from the robot)")
        low, high = limits.position[:, 0], limits.position[:, 1]
        outside = np.argwhere((via_arr < low) | (via_arr > high))
        if outside.size:
            k, j = (int(i) for i in outside[0])
            raise InvalidInput(
                f"via[{k}, {j}] = {via_arr[k, j]:.6g} rad ({np.rad2deg(via_arr[k, j]):.6g} deg) is "
                f"outside the position limits of joint {j}: [{low[j]:.6g}, {high[j]:.6g}] rad"
            )
        self.via = via_arr
        self.limits = limits
        self.virtual_points: VirtualPoints = virtual_points
        self.boundary = boundary if boundary is not None else BoundaryConditions()
        # (2, 3, dof): [start, end] x [velocity, acceleration, jerk], SI.
        self.boundary_array = self.boundary.as_array(dof)
        caps = np.stack([limits.velocity, limits.acceleration, limits.jerk])
        beyond = np.argwhere(np.abs(self.boundary_array) > caps[None])
        if beyond.size:
            side, order, j = (int(i) for i in beyond[0])
            kind = ("velocity", "acceleration", "jerk")[order]
            raise InvalidInput(
                f"boundary.{('start', 'end')[side]}_{kind} of joint {j} is "
                f"{self.boundary_array[side, order, j]:.6g} but the {kind} limit is "
                f"{caps[order, j]:.6g}: no trajectory can start or end beyond its limits"
            )
        if virtual_points not in ("free", "midpoint"):
            raise InvalidInput(
                f"virtual_points must be 'free' or 'midpoint', got {virtual_points!r}"
            )
        shortest, longest = check_interval_bounds(interval_bounds)
        self.n_var = n_intervals(via_arr.shape[0], virtual_points)
        self.lower = np.full(self.n_var, shortest)
        self.upper = np.full(self.n_var, longest)
        # (4, dof) bands: position bounds, then +/- velocity, acceleration and jerk limits.
        self.band_lower, self.band_upper = limits.bands()
        self.band_scale = 0.5 * (self.band_upper - self.band_lower)
        # An unbounded band (a continuous joint's positions) has its middle at 0 and an infinite
        # half-width: every value lies at its centre, never near a bound.
        bounded = np.isfinite(self.band_scale)
        with np.errstate(invalid="ignore"):  # inf + -inf where unbounded
            self.band_mid = np.where(bounded, 0.5 * (self.band_upper + self.band_lower), 0.0)
        if not (np.isfinite(margin) and margin >= 0):
            raise InvalidInput(f"margin must be a distance >= 0 in metres, got {margin}")
        self.collision = collision
        self.margin = float(margin)
        # The certificate resolves finely where the decision depends on it: within
        # FINE.resolution / 2 of the true clearance wherever that is below the margin plus
        # FINE.below. Measured on the paper's obstacle scenes (swarm, seeds 0-2): minimum times
        # 0.9-2.4 % lower and fronts of more hypervolume than with the collision resolution
        # alone, which refused members that truly clear by a few millimetres (docs/method.md).
        self.fine = Fine(below=self.margin + FINE.below, resolution=FINE.resolution)
        if collision is not None:
            self._check_via_clearance()

    def _check_via_clearance(self) -> None:
        """Every trajectory passes through the via-points: one in collision makes all fail."""
        assert self.collision is not None  # called only when there is a checker
        found = self.collision.distances(self.via)
        bad = np.flatnonzero(found.distance <= self.margin)
        if bad.size:
            k = int(bad[0])
            which = "start" if k == 0 else ("end" if k == self.via.shape[0] - 1 else "via")
            raise InvalidInput(
                f"obstacle {int(self.collision.owner[found.obstacle[k]])} is "
                f"{found.distance[k]:.4g} m from link "
                f"{self.collision.links[int(found.link[k])].name!r} at the {which} configuration "
                f"via[{k}] (margin {self.margin} m): no trajectory through it can avoid it"
            )
        checker = self.collision
        apart = checker.self_pair_distances(self.via)  # (n, pairs)
        close = np.flatnonzero(apart.min(axis=1, initial=np.inf) <= 2.0 * self.margin)
        if close.size:
            k = int(close[0])
            a, b = checker.self_pairs[int(np.argmin(apart[k]))]
            first, second = checker.links[a], checker.links[b]
            raise InvalidInput(
                f"via[{k}] puts link boxes {first.name!r} (link {first.link!r}) and "
                f"{second.name!r} (link {second.link!r}) {apart[k].min():.4g} m apart, within "
                f"twice the margin ({2.0 * self.margin:g} m; self-collision): no trajectory "
                "through it can avoid it. The boxes enclose their links, so links that nearly "
                "touch can overlap as boxes: if this pair cannot collide, disable it with the "
                "robot's SRDF (Robot.from_urdf(..., srdf=...), or robot.srdf in a scenario)"
            )

    @property
    def dof(self) -> int:
        return int(self.via.shape[1])

    @property
    def reference_point(self) -> np.ndarray:
        """A fixed hypervolume reference: the longest duration and the jerk bound.

        Every feasible trajectory has ``S1 <= n_h * high`` and, since an RMS never exceeds a
        peak, ``S2 <= sum(limits.jerk)``.
        """
        return np.array([self.upper.sum(), float(self.limits.jerk.sum())])

    def check_candidates(self, X: object) -> np.ndarray:
        """``X`` as a read-only ``(m, n_var)`` array of positive intervals, or
        :class:`InvalidInput`."""
        arr = as_float_array("X", X, (None, self.n_var))
        if np.any(arr <= 0):
            raise InvalidInput("X must hold strictly positive intervals (seconds)")
        return arr

    def build(self, X: object) -> Construction:
        """The splines of candidates ``X`` ``(m, n_var)`` in batch (span coefficients, control
        points, objectives): :func:`hybridplan.trajectory.spline.build_batch`."""
        X = self.check_candidates(X)
        return build_batch(X, self.via, self.boundary_array, self.virtual_points)

    def evaluate(self, X: object, rivals: Rivals | None = None) -> Evaluation:
        """Objectives and exact constraint violation of candidates ``X`` ``(m, n_var)``.

        With ``rivals`` (a swarm's, :class:`.pareto.Rivals`), a candidate that leaves its limits
        and loses to them whatever its clearance, as its time-scaled copy does, is not certified
        (:attr:`Evaluation.certified`): the swarm decides the same for any clearance it could
        have, and its feasible share counts it infeasible either way. On scene (c) of the paper
        a fifth of the swarm's candidates, a quarter of its certificate time."""
        X = self.check_candidates(X)
        built = build_batch(X, self.via, self.boundary_array, self.virtual_points)
        check = limit_check(built.coeffs, built.intervals, self.band_lower, self.band_upper)
        excess = check.excess / self.band_scale
        objectives = np.stack([built.duration, built.jerk_objective], axis=1)
        floor = excess.sum(axis=(1, 2))
        m = objectives.shape[0]
        certify = np.ones(m, bool)
        if rivals is not None and rivals.personal_F.shape != objectives.shape:
            raise InvalidInput(
                f"rivals must hold one personal best per candidate, shape {objectives.shape}, "
                f"but personal_F has shape {rivals.personal_F.shape}"
            )
        if rivals is not None and self.collision is not None:
            scale = safe_time_scale(check.time_scale, check.time_scale_error)
            _, copy_F, copied = self._copies(X, objectives, scale)
            copy_beaten = np.ones(m, bool)
            copy_beaten[copied] = rivals.repository_beats(copy_F, np.zeros(copy_F.shape[0]))
            certify = ~((floor > 0) & copy_beaten & rivals.beaten(objectives, floor))
        clearance = np.full(m, np.nan)
        if np.any(certify):
            clearance[certify] = self._clearance(
                built.coeffs[certify], built.intervals[certify], stop_above=self.margin
            )
        collision = collision_term(clearance, self.margin)
        violation = floor + np.where(certify, collision, 0.0)
        return Evaluation(
            objectives,
            violation,
            excess,
            check.time_scale,
            check.time_scale_error,
            clearance,
            collision,
            certify,
        )

    def _clearance(self, coeffs: np.ndarray, spans: np.ndarray, stop_above: float) -> np.ndarray:
        if self.collision is None:
            return np.full(coeffs.shape[0], np.inf)
        return self.collision.clearance(coeffs, spans, stop_above, self.fine).certified

    def certified_clearance(self, X: object) -> np.ndarray:
        """Certified clearance (m) of candidates ``X``, refined to the checker's resolution
        wherever the minimum may lie (not only as far as the margin needs)."""
        built = self.build(X)
        return self._clearance(built.coeffs, built.intervals, stop_above=np.inf)

    def time_scaled_copies(
        self, X: np.ndarray, evaluation: Evaluation
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each candidate with every interval multiplied by its exact :attr:`Evaluation.time_scale`.

        The copies lie on the boundary of the velocity/acceleration/jerk limits and their
        objectives follow from the scaling law (``S1 -> c S1``, ``S2 -> c**-3 S2``), so they
        cost no evaluation. The margin of :attr:`Evaluation.safe_time_scale` keeps them inside
        the limits despite rounding. Copies outside the interval bounds, or of candidates that
        leave the position limits, are dropped, and so are those of candidates not
        :attr:`~Evaluation.certified` (they lose to the rivals whatever their clearance). Time
        scaling leaves the geometric path unchanged, so a copy keeps its original's clearance
        and collision term. Returns ``(X, F, CV)``.
        """
        scaled, F, ok = self._copies(X, evaluation.objectives, evaluation.safe_time_scale)
        kept = evaluation.certified[ok]
        return scaled[kept], F[kept], evaluation.collision[ok][kept]

    def _copies(
        self, X: np.ndarray, F: np.ndarray, scale: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The time-scaled copies of candidates ``X`` (objectives ``F``) by ``scale`` ``(m,)``
        that stay inside the interval bounds: their intervals and objectives, and the mask of
        the candidates they come from."""
        scaled = X * scale[:, None]
        ok = np.isfinite(scale) & np.all((scaled >= self.lower) & (scaled <= self.upper), axis=1)
        factors = np.stack([scale[ok], scale[ok] ** -3.0], axis=1)
        return scaled[ok], F[ok] * factors, ok

    def extrema(self, X: object) -> Extrema:
        """Exact extrema ``(m, 4, dof)`` of position, velocity, acceleration and jerk."""
        built = self.build(X)
        return extrema(built.coeffs, built.intervals)

    def spline(self, h: object) -> ViaPointSpline:
        """The trajectory of one decision vector ``h`` ``(n_var,)``."""
        return ViaPointSpline(self.via, h, self.virtual_points, self.boundary)
