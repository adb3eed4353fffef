"""The collision checker: distances between a robot's link boxes and the obstacles.

Paper section 4.1: every link is enclosed in a rectangular prism (the robot's
:attr:`~hybridplan.Robot.links`), obstacles are convex shapes (:mod:`.shapes`), and the
clearance is the minimum GJK distance (coal) over link-obstacle pairs and over time (eq. 14).
:class:`CollisionChecker` wires the pieces, each a module of its own:

- :mod:`.kinematics`: the link boxes' frames for whole batches of configurations;
- :mod:`.broadphase`: vectorised bounds on every pair's distance, which settle most pairs;
- :mod:`.narrowphase`: GJK for the pairs the bounds leave open;
- :mod:`.certificate`: the clearance over the continuous motion, certified between samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import check_bool, check_number
from ..config import MIN_COLLISION_RESOLUTION
from ..errors import InvalidInput
from ..robot import LinkBox, Robot
from . import certificate
from .broadphase import PairBounds
from .certificate import Clearance, Frames, Profiles
from .kinematics import axis_distances, link_frames, link_lever_arms, pose_stack
from .narrowphase import NarrowPhase
from .shapes import as_obstacles, obstacle_owners


@dataclass(frozen=True)
class Distances:
    """Minimum distance per configuration and where it occurs.

    ``distance`` ``(k,)`` m (negative: penetration depth); ``link``/``obstacle`` ``(k,)``
    indices of the closest pair; ``point_link``/``point_obstacle`` ``(k, 3)`` witness points in
    the world frame and ``normal`` ``(k, 3)`` from the link toward the obstacle (``nan`` where
    the minimum came from a bound rather than GJK).
    """

    distance: np.ndarray
    link: np.ndarray
    obstacle: np.ndarray
    point_link: np.ndarray
    point_obstacle: np.ndarray
    normal: np.ndarray


@dataclass(frozen=True)
class PairDistance:
    """One pair's signed distance (m), witness points (world frame) and unit normal from the
    link toward the obstacle."""

    distance: float
    point_link: np.ndarray
    point_obstacle: np.ndarray
    normal: np.ndarray


class CollisionChecker:
    """Distances between a robot's link boxes and a set of obstacles.

    Parameters
    ----------
    robot : Robot
    obstacles : sequence of obstacles from :mod:`hybridplan.collision.shapes` (unions are split)
    links : sequence of LinkBox, optional
        The boxes enclosing the links; by default the robot's own (:attr:`Robot.links`).
    resolution : float
        Largest motion (m) of any point of the arm between two samples where the certificate is
        still inconclusive; the certified clearance is within ``resolution / 2`` of the truth.
    self_collision : bool
        Also check the boxes that are not neighbours along the chain against each other (off by
        default). The clearance then bounds the smaller of the obstacle distance and half the
        self distance.
    """

    def __init__(
        self,
        robot: Robot,
        obstacles: object,
        links: Sequence[LinkBox] | None = None,
        resolution: float = 0.02,
        self_collision: bool = False,
    ) -> None:
        resolution = check_number("resolution", resolution, MIN_COLLISION_RESOLUTION, unit="metres")
        check_bool("self_collision", self_collision)
        if links is not None:
            robot = robot.with_links(links)  # checks every box against the robot
        if not robot.links:
            raise InvalidInput(
                f"robot {robot.name} carries no link boxes (Robot.links is empty): give it "
                "some with robot.with_links((LinkBox(...), ...)), or load a URDF with "
                "Robot.from_urdf(..., collision=True)"
            )
        self.robot = robot
        self.links = robot.links
        self.parts = as_obstacles(obstacles)
        self._obstacles = obstacles  # as given, to rebuild the checker when unpickled
        # owner[i]: the index, in the caller's sequence, of the obstacle part i belongs to.
        self.owner = obstacle_owners(obstacles)
        self.resolution = float(resolution)
        self.link_lever_arms = link_lever_arms(robot, self.links)  # (L, dof)
        self.lever_arms = self.link_lever_arms.max(axis=0, initial=0.0)
        unbounded = np.flatnonzero(~np.isfinite(self.lever_arms) | (self.lever_arms > 1e6))
        if unbounded.size:
            j = int(unbounded[0])
            raise InvalidInput(
                f"robot {robot.name}: joint {robot.joint_names[j]!r} moves the link boxes by an "
                f"unbounded amount (lever arm {self.lever_arms[j]:.3g} m): give its prismatic "
                "successors finite position limits"
            )
        # Self-collision: boxes that are not neighbours along the chain, nor a pair the robot
        # disables (an SRDF's). Both boxes move, so their distance changes at most twice as fast
        # as a link-obstacle distance; the search works on half of it, which obeys the same
        # certificate.
        self.self_pairs = self_collision_pairs(robot) if self_collision else []
        self._bounds = PairBounds(self.links, self.parts, self.self_pairs)
        self._narrow = NarrowPhase(self.links, self.parts, self.self_pairs)

    def __reduce__(self) -> tuple:
        # coal's distance functors do not pickle: a copy (for a worker process) is rebuilt from
        # the constructor's arguments.
        args = (self.robot, self._obstacles, None, self.resolution, bool(self.self_pairs))
        return (CollisionChecker, args)

    # ------------------------------------------------------------------ per configuration

    def link_poses(self, Q: np.ndarray) -> np.ndarray:
        """World poses of the link boxes' centres, ``(k, n_links, 4, 4)``."""
        return pose_stack(*self.link_frames(Q))

    def link_frames(self, Q: np.ndarray) -> Frames:
        """Rotations ``(k, L, 3, 3)`` and centres ``(k, L, 3)`` of the link boxes."""
        return link_frames(self.robot, self.links, Q)

    def motion_frames(self, Q: np.ndarray) -> tuple[Frames, np.ndarray]:
        """:meth:`link_frames` and each box's distance from each joint's axis, ``(k, L, dof)``
        (:func:`.kinematics.axis_distances`): the lever arms of the configuration."""
        return axis_distances(self.robot, self.links, self.link_lever_arms, Q)

    def bound_pairs(self, frames: Frames) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds ``(k, P)`` on every pair's distance (:class:`PairBounds`)."""
        return self._bounds(frames)

    def pair_distances(
        self,
        frames: Frames,
        cap: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
        closest_only: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Every pair's signed distance at the frames, exact (GJK) where it can be below
        ``cap (k,)``; see :meth:`.narrowphase.NarrowPhase.distances`. ``bounds`` may be passed
        when already computed for these frames."""
        bounds = self._bounds(frames) if bounds is None else bounds
        return self._narrow.distances(frames, bounds, cap, closest_only)

    def distances(self, Q: object) -> Distances:
        """Exact minimum link-obstacle distance for configurations ``Q (k, dof)`` (rad)."""
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.robot.dof:
            raise InvalidInput(f"Q must have shape (k, {self.robot.dof}) but has shape {Q.shape}")
        k = Q.shape[0]
        if k == 0:
            empty = np.zeros((0, 3))
            none = np.zeros(0, int)
            return Distances(np.zeros(0), none, none, empty, empty, empty)
        frames = self.link_frames(Q)
        value, _ = self.pair_distances(frames, np.full(k, np.inf))
        flat = value[:, : len(self.links) * len(self.parts)]  # link-obstacle pairs only
        arg = flat.argmin(axis=1) if flat.shape[1] else np.zeros(k, int)
        link, obstacle = np.unravel_index(arg, (len(self.links), max(len(self.parts), 1)))
        points = np.full((3, k, 3), np.nan)
        distance = flat[np.arange(k), arg] if flat.shape[1] else np.full(k, np.inf)
        for i in range(k) if self.parts else ():
            # The precise solve's distance goes with its witness points and normal.
            distance[i], *points[:, i] = self._narrow.precise(
                frames, i, int(link[i]), int(obstacle[i])
            )
        return Distances(distance, link, obstacle, *points)

    def self_distances(self, Q: object) -> np.ndarray:
        """Smallest distance between the link boxes of :attr:`self_pairs`, ``(k,)`` m (``inf``
        when self-collision checking is off)."""
        return self.self_pair_distances(Q).min(axis=1, initial=np.inf)

    def self_pair_distances(self, Q: object) -> np.ndarray:
        """Distance between the link boxes of each of :attr:`self_pairs`, ``(k, len(self_pairs))``
        m."""
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.robot.dof:
            raise InvalidInput(f"Q must have shape (k, {self.robot.dof}) but has shape {Q.shape}")
        if not self.self_pairs or Q.shape[0] == 0:
            return np.zeros((Q.shape[0], len(self.self_pairs)))
        value, _ = self.pair_distances(
            self.link_frames(Q), np.full(Q.shape[0], np.inf), closest_only=False
        )
        return 2.0 * value[:, len(self.links) * len(self.parts) :]

    def pair(self, q: object, link: int, part: int) -> PairDistance:
        """Signed distance between link box ``link`` and obstacle part ``part`` at ``q (dof,)``,
        with the witness points and the unit normal from the link toward the obstacle."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.dof,):
            raise InvalidInput(f"q must have shape ({self.robot.dof},) but has shape {q.shape}")
        self._check_pair(link, part)
        return PairDistance(*self._narrow.precise(self.link_frames(q[None]), 0, link, part))

    def _check_pair(self, link: int, part: int) -> None:
        if not (0 <= link < len(self.links) and 0 <= part < len(self.parts)):
            raise InvalidInput(
                f"pair ({link}, {part}) out of range: {len(self.links)} links and "
                f"{len(self.parts)} obstacle parts"
            )

    def _batch_input(self, Q: object, pairs: Sequence[tuple[int, int]]) -> np.ndarray:
        """``Q`` as ``(K, dof)`` floats, one configuration per pair of ``pairs``, each pair in
        range; :class:`InvalidInput` otherwise."""
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.robot.dof or Q.shape[0] != len(pairs):
            raise InvalidInput(
                f"Q must have shape ({len(pairs)}, {self.robot.dof}), one configuration per "
                f"pair, but has shape {Q.shape}"
            )
        for link, part in pairs:
            self._check_pair(link, part)
        return Q

    def pair_batch(
        self, Q: object, pairs: Sequence[tuple[int, int]], frames: Frames | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`pair` for many configurations at once: the signed distance ``(K,)``, the
        witness point on the link ``(K, 3)`` and the unit normal ``(K, 3)`` of the pair
        ``pairs[k] = (link, part)`` at ``Q[k]`` (``Q (K, dof)``, rad).

        The link frames of all ``K`` configurations come from one batch kinematics call (per
        configuration, that call costs more than the GJK solve), or are ``frames`` when given
        (:meth:`link_frames` of ``Q``)."""
        Q = self._batch_input(Q, pairs)
        distance = np.zeros(len(pairs))
        point, normal = np.zeros((len(pairs), 3)), np.zeros((len(pairs), 3))
        if not pairs:
            return distance, point, normal
        frames = self.link_frames(Q) if frames is None else frames
        for k, (link, part) in enumerate(pairs):
            distance[k], point[k], _, normal[k] = self._narrow.precise(frames, k, link, part)
        return distance, point, normal

    # ------------------------------------------------------------------ over the motion

    def clearance(
        self,
        coeffs: np.ndarray,
        spans: np.ndarray,
        stop_above: float | np.ndarray = np.inf,
        fine: certificate.Fine | None = None,
    ) -> Clearance:
        """Certified clearance of a batch of trajectories: :func:`.certificate.clearance`."""
        return certificate.clearance(self, coeffs, spans, stop_above, fine)

    def pair_profiles(self, coeffs: np.ndarray, spacing: float, cap: float) -> Profiles:
        """Every link-obstacle pair's distance along one trajectory:
        :func:`.certificate.pair_profiles`."""
        return certificate.pair_profiles(self, coeffs, spacing, cap)


def self_collision_pairs(robot: Robot) -> list[tuple[int, int]]:
    """The index pairs ``(a, b)``, ``a < b``, of the robot's link boxes the self-collision
    check measures: boxes at least two carrying joints apart along the chain (counting only
    joints that carry a box: boxes on the same joint are one rigid body, and boxes on
    consecutive ones touch at their joint by construction), and not a pair of links in
    :attr:`Robot.disabled_pairs`."""
    links = robot.links
    carriers = sorted({box.joint for box in links})
    rank = [carriers.index(box.joint) for box in links]
    return [
        (a, b)
        for a in range(len(links))
        for b in range(a + 1, len(links))
        if abs(rank[b] - rank[a]) >= 2
        and frozenset((links[a].link, links[b].link)) not in robot.disabled_pairs
    ]
