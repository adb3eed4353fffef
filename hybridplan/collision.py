"""Minimum distance between the arm's link boxes and the obstacles, certified over the motion.

Paper section 4.1: every link is enclosed in a rectangular prism, obstacles are convex shapes, and
the clearance is the minimum GJK distance (coal) over link-obstacle pairs and over time (eq. 14).

"Over time" means the continuous motion, not only samples. A revolute joint ``j`` turning by
``dq_j`` moves any point of the links it carries at most ``|dq_j| R_j``, with ``R_j`` the largest
distance from the joint's origin to such a point (a constant of the chain). On a stretch of a
knot span, in its local coordinate ``u``, no point of the arm therefore moves farther than
``sum_j max|dq_j/du| R_j``, the derivative bounded by the Bernstein hull of its restriction to
the stretch: a property of the geometric path, unchanged by time scaling. Distance is
1-Lipschitz in the points' positions, so between two samples the clearance is at least
``(d_0 + d_1 - motion) / 2``. That bound, minimised over the intervals, is the *certified*
clearance. Intervals whose bound is inconclusive are bisected, down to a motion of
``resolution`` metres, so far from the obstacles a few samples suffice.

Distances at a sample are exact where they can matter: per pair, the exact distance from the
link box to the obstacle's bounding-sphere centre minus the obstacle's outer and inner radii
brackets the pair's distance (vectorised; exact for spheres), and GJK runs only for the pairs
whose bracket can still hold the minimum.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import coal
import numpy as np

from .errors import InvalidInput, PlanningFailed
from .geometry import Box, Capsule, Cylinder, LinkBox, Sphere, as_obstacles
from .limits import bernstein_matrix, derivative_coeffs
from .robot import Robot

_AXES = {"X": 0, "Y": 1, "Z": 2}
# The first sampling grid moves the arm at most this many resolutions per interval; finer
# intervals come from bisection only where the certificate needs them.
_FIRST_GRID = 64.0
# ... with at most this many intervals per span. A wildly overshooting spline (a tiny interval
# beside a long one) can have a travel bound of kilometres; a grid proportional to it cost
# thousands of samples per span, while bisection refines only where the bound is inconclusive
# and one sample in collision settles the whole trajectory.
_FIRST_GRID_MAX = 64
_BERNSTEIN_4 = bernstein_matrix(4)  # the velocity (in x) of a quintic span is a quartic


def _joint_kinds(robot: Robot) -> list[tuple[str, int]]:
    """``("R" | "P", axis)`` per joint; only axis-aligned 1-DoF joints are vectorised."""
    kinds = []
    for jid in range(1, robot.model.njoints):
        name = robot.model.joints[jid].shortname()  # e.g. JointModelRZ, JointModelPX
        kind, axis = name[-2], name[-1]
        if not name.startswith("JointModel") or kind not in "RP" or axis not in _AXES:
            raise InvalidInput(
                f"robot {robot.name}: joint {robot.joint_names[jid - 1]!r} is a {name}; the "
                "collision checker supports revolute and prismatic joints about x, y or z"
            )
        if robot.model.parents[jid] != jid - 1:
            raise InvalidInput(f"robot {robot.name}: only serial chains are supported")
        kinds.append((kind, _AXES[axis]))
    return kinds


def _right_multiply(R: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``R @ M`` for a stack ``R (..., 3, 3)`` and one ``M (3, 3)``, as three fused products
    (numpy's stacked matmul and reshaped GEMM of 3x3 matrices were measured much slower)."""
    return R[..., 0:1] * M[0] + R[..., 1:2] * M[1] + R[..., 2:3] * M[2]


def _apply(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R @ v`` for a stack ``R (..., 3, 3)`` and one vector ``v (3,)``."""
    return R[..., 0] * v[0] + R[..., 1] * v[1] + R[..., 2] * v[2]


def _pose_stack(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    out = np.zeros(R.shape[:-2] + (4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = p
    out[..., 3, 3] = 1.0
    return out


def joint_frames(robot: Robot, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``(k, dof, 3, 3)`` and origins ``(k, dof, 3)`` of the joint frames for
    configurations ``Q (k, dof)``.

    The product of the model's constant joint placements and the joint motions, vectorised over
    configurations. Written by hand because Pinocchio's Python API evaluates one configuration
    per call, and the certified clearance needs hundreds of thousands per swarm iteration; it is
    checked against :meth:`Robot.forward_kinematics` in the tests.
    """
    k = Q.shape[0]
    rots = np.empty((k, robot.dof, 3, 3))
    origins = np.empty((k, robot.dof, 3))
    R = np.broadcast_to(np.eye(3), (k, 3, 3))
    p = np.zeros((k, 3))
    for j, (kind, axis) in enumerate(_joint_kinds(robot)):
        placement = robot.model.jointPlacements[j + 1]
        p = p + _apply(R, placement.translation)
        R = _right_multiply(R, placement.rotation)
        q = Q[:, j]
        if kind == "R":
            # Rotation about local axis e: the two other columns turn into each other.
            a, b = [(1, 2), (2, 0), (0, 1)][axis]
            c, s = np.cos(q)[:, None], np.sin(q)[:, None]
            turned = np.empty_like(R)
            turned[:, :, axis] = R[:, :, axis]
            turned[:, :, a] = c * R[:, :, a] + s * R[:, :, b]
            turned[:, :, b] = c * R[:, :, b] - s * R[:, :, a]
            R = turned
        else:
            p = p + R[:, :, axis] * q[:, None]
        rots[:, j] = R
        origins[:, j] = p
    return rots, origins


def joint_poses(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """World poses of the joint frames for configurations ``Q (k, dof)``: ``(k, dof, 4, 4)``."""
    return _pose_stack(*joint_frames(robot, Q))


def lever_arms(robot: Robot, links: tuple[LinkBox, ...]) -> np.ndarray:
    """``R_j`` ``(dof,)``: an upper bound, valid in every configuration, on the distance from
    joint ``j``'s origin to any point of the boxes it moves (1 for prismatic joints, whose motion
    moves every carried point at the joint's own speed)."""
    poses = joint_poses(robot, np.zeros((1, robot.dof)))[0]
    origins = poses[:, :3, 3]
    kinds = _joint_kinds(robot)
    # Distances between consecutive joint origins are constant along a chain of revolute joints
    # (a prismatic joint changes them: its stroke is bounded by the position limits).
    step = np.linalg.norm(np.diff(origins, axis=0), axis=1)
    for j, (kind, _) in enumerate(kinds[1:], start=1):
        if kind == "P":
            stroke = np.max(np.abs(robot.position_limits[j]))
            step[j - 1] += stroke
    out = np.zeros(robot.dof)
    for j in range(robot.dof):
        if kinds[j][0] == "P":
            out[j] = 1.0
            continue
        for box in links:
            if box.joint < j:
                continue
            reach = step[j : box.joint].sum() + np.linalg.norm(box.placement[:3, 3])
            out[j] = max(out[j], reach + box.bounding_radius)
    return out


def _inner_radius(part: object) -> float:
    """Radius of a sphere about the part's bounding-sphere centre that lies inside the part."""
    if isinstance(part, Sphere):
        return float(part.radius)
    if isinstance(part, Box):
        return float(np.min(part.size)) / 2.0
    if isinstance(part, Cylinder):
        return float(min(part.radius, part.length / 2.0))
    if isinstance(part, Capsule):
        return float(part.radius)
    return 0.0  # a convex hull: its centroid is inside, with no radius to spare


def _warm_request() -> coal.DistanceRequest:
    request = coal.DistanceRequest()
    request.gjk_initial_guess = coal.GJKInitialGuess.CachedGuess
    return request


# The cached guess of a fresh request: every trajectory's GJK calls start from it.
_GUESS = coal.DistanceRequest().cached_gjk_guess.copy()
_SUPPORT_GUESS = coal.DistanceRequest().cached_support_func_guess.copy()


# Witness points feed the refinement's distance gradients: GJK to 1e-10 m instead of the default
# 1e-6 m (curved shapes such as cylinders otherwise give gradients noisy to ~1e-4), EPA to 1e-8 m
# (at 1e-9 and below coal 3.0.3's EPA fails on some shallow box-cylinder penetrations and
# returns -DBL_MAX).
_PRECISE = coal.DistanceRequest()
_PRECISE.gjk_tolerance = 1e-10
_PRECISE.epa_tolerance = 1e-8
_IMPLAUSIBLE = 1e6  # m: no distance between a robot and its workspace comes near


def _transform(pose: np.ndarray) -> coal.Transform3s:
    tf = coal.Transform3s()
    tf.setRotation(np.ascontiguousarray(pose[:3, :3]))
    tf.setTranslation(np.ascontiguousarray(pose[:3, 3]))
    return tf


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


@dataclass(frozen=True)
class Profiles:
    """Link-obstacle distances at samples along one trajectory: the span and local coordinate
    ``x`` of each sample ``(k,)``, and ``distance`` ``(k, n_links, n_parts)`` m."""

    span: np.ndarray
    x: np.ndarray
    distance: np.ndarray


@dataclass(frozen=True)
class Clearance:
    """Clearance of a batch of trajectories, ``(m,)`` each.

    ``certified`` is a lower bound on the distance over the whole continuous motion (with
    self-collision on: on the smaller of the obstacle distance and half the self distance);
    ``sampled`` the smallest distance at the samples (exact); ``time`` when it occurs (s);
    ``samples`` how many configurations were checked and ``gjk`` how many GJK calls that took.
    """

    certified: np.ndarray
    sampled: np.ndarray
    time: np.ndarray
    samples: np.ndarray
    gjk: np.ndarray


class CollisionChecker:
    """Distances between a robot's link boxes and a set of obstacles.

    Parameters
    ----------
    robot : Robot
    obstacles : sequence of obstacles from :mod:`hybridplan.geometry` (unions are split)
    links : tuple of LinkBox
        The boxes enclosing the links; :func:`hybridplan.geometry.puma560_link_boxes` for the
        PUMA560.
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
        links: tuple[LinkBox, ...],
        resolution: float = 0.02,
        self_collision: bool = False,
    ) -> None:
        if not (np.isfinite(resolution) and resolution > 0):
            raise InvalidInput(
                f"resolution must be a positive distance in metres, got {resolution}"
            )
        for i, box in enumerate(links):
            if not isinstance(box, LinkBox) or not 0 <= box.joint < robot.dof:
                raise InvalidInput(
                    f"links[{i}] must be a LinkBox on a joint in 0..{robot.dof - 1}, got {box!r}"
                )
        self.robot = robot
        self.links = tuple(links)
        self.parts = as_obstacles(obstacles)
        self._obstacles = obstacles  # as given, to rebuild the checker when unpickled
        # owner[i]: the index, in the caller's sequence, of the obstacle part i belongs to.
        listed = obstacles if isinstance(obstacles, (list, tuple)) else (obstacles,)
        self.owner = np.repeat(
            np.arange(len(listed)), [len(as_obstacles(item)) for item in listed]
        ).astype(int)
        self.resolution = float(resolution)
        self.lever_arms = lever_arms(robot, self.links)
        unbounded = np.flatnonzero(~np.isfinite(self.lever_arms) | (self.lever_arms > 1e6))
        if unbounded.size:
            j = int(unbounded[0])
            raise InvalidInput(
                f"robot {robot.name}: joint {robot.joint_names[j]!r} moves the link boxes by an "
                f"unbounded amount (lever arm {self.lever_arms[j]:.3g} m): give its prismatic "
                "successors finite position limits"
            )
        self._link_half = np.stack([b.half_extents for b in self.links])
        spheres = [p.bounding_sphere() for p in self.parts]
        self._obs_center = np.array([c for c, _ in spheres]).reshape(-1, 3)
        self._obs_outer = np.array([r for _, r in spheres])
        self._obs_inner = np.array([_inner_radius(p) for p in self.parts])
        self._obs_tf = [_transform(p.pose()) for p in self.parts]
        # ComputeDistance keeps raw pointers to the shapes: hold them for the checker's lifetime.
        self._link_geoms = [b.coal_geometry() for b in self.links]
        self._obs_geoms = [p.coal_geometry() for p in self.parts]
        self._pairs = [
            [coal.ComputeDistance(lg, og) for og in self._obs_geoms] for lg in self._link_geoms
        ]
        # One request per pair, seeded with the pair's last GJK result: successive calls of a
        # pair are mostly neighbouring samples, so the previous solution is a good warm start.
        self._requests = [[_warm_request() for _ in self.parts] for _ in self.links]
        # Self-collision: boxes that are not neighbours along the chain (neighbours touch by
        # construction at their joint). Both boxes move, so their distance changes at most twice
        # as fast as a link-obstacle distance; the search works on half of it, which obeys the
        # same certificate.
        self.self_pairs = (
            [(a, b) for a in range(len(self.links)) for b in range(a + 2, len(self.links))]
            if self_collision
            else []
        )
        self._self_compute = [
            coal.ComputeDistance(self._link_geoms[a], self._link_geoms[b])
            for a, b in self.self_pairs
        ]
        self._self_requests = [_warm_request() for _ in self.self_pairs]
        self._link_inner = np.min(self._link_half, axis=1)
        self._link_outer = np.linalg.norm(self._link_half, axis=1)

    def __reduce__(self) -> tuple:
        # coal's distance functors do not pickle: a copy (for a worker process) is rebuilt from
        # the constructor's arguments, with fresh warm-start requests.
        args = (self.robot, self._obstacles, self.links, self.resolution, bool(self.self_pairs))
        return (CollisionChecker, args)

    # ------------------------------------------------------------------ per configuration

    def link_poses(self, Q: np.ndarray) -> np.ndarray:
        """World poses of the link boxes' centres, ``(k, n_links, 4, 4)``."""
        return _pose_stack(*self._link_frames(Q))

    def _link_frames(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rotations ``(k, L, 3, 3)`` and centres ``(k, L, 3)`` of the link boxes."""
        rots, origins = joint_frames(self.robot, Q)
        R = np.empty((Q.shape[0], len(self.links), 3, 3))
        p = np.empty((Q.shape[0], len(self.links), 3))
        for i, box in enumerate(self.links):
            Rj = rots[:, box.joint]
            R[:, i] = _right_multiply(Rj, box.placement[:3, :3])
            p[:, i] = origins[:, box.joint] + _apply(Rj, box.placement[:3, 3])
        return R, p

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
        frames = self._link_frames(Q)
        value, _ = self._pair_distances(frames, np.full(k, np.inf))
        flat = value[:, : len(self.links) * len(self.parts)]  # link-obstacle pairs only
        arg = flat.argmin(axis=1) if flat.shape[1] else np.zeros(k, int)
        link, obstacle = np.unravel_index(arg, (len(self.links), max(len(self.parts), 1)))
        points = np.full((3, k, 3), np.nan)
        distance = flat[np.arange(k), arg] if flat.shape[1] else np.full(k, np.inf)
        for i in range(k) if self.parts else ():
            # The precise solve's distance goes with its witness points and normal.
            distance[i], *points[:, i] = self._gjk(frames, i, int(link[i]), int(obstacle[i]))
        return Distances(distance, link, obstacle, *points)

    def _bounds(self, frames: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds ``(k, P)`` on every pair's signed distance: the ``L * O``
        link-obstacle pairs (row-major), then half of each self-collision pair's distance.

        With ``s`` the exact signed distance from a link box to an obstacle's sphere centre,
        the obstacle lies within its bounding radius of that centre and contains a ball of its
        inner radius around it, so ``s - r_out <= distance <= s - r_in``. For a sphere obstacle
        both are the exact distance and GJK is not needed at all.
        """
        rot, centre = frames  # (k, L, 3, 3), (k, L, 3)
        rel = self._obs_center[None, None, :, :] - centre[:, :, None, :]  # (k, L, O, 3)
        # The obstacle centre in the box frame, R^T rel, written out (einsum was slower here).
        rt = rot[:, :, None]
        local = np.abs(
            rt[..., 0, :] * rel[..., 0:1]
            + rt[..., 1, :] * rel[..., 1:2]
            + rt[..., 2, :] * rel[..., 2:3]
        )
        excess = local - self._link_half[None, :, None, :]
        outside = np.linalg.norm(np.maximum(excess, 0.0), axis=-1)
        inside = np.minimum(excess.max(axis=-1), 0.0)  # minus the depth when inside
        signed = outside + inside
        lower = (signed - self._obs_outer[None, None, :]).reshape(rot.shape[0], -1)
        upper = (signed - self._obs_inner[None, None, :]).reshape(rot.shape[0], -1)
        if self.self_pairs:
            a, b = np.array(self.self_pairs).T
            gap = np.linalg.norm(centre[:, a] - centre[:, b], axis=-1)
            lower = np.concatenate(
                [lower, 0.5 * (gap - self._link_outer[a] - self._link_outer[b])], 1
            )
            upper = np.concatenate(
                [upper, 0.5 * (gap - self._link_inner[a] - self._link_inner[b])], 1
            )
        return lower, upper

    def _pair_distances(
        self,
        frames: tuple[np.ndarray, np.ndarray],
        cap: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
        closest_only: bool = True,
        owner: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance of every pair ``(k, L, O)``, exact where it can be below ``cap (k,)``
        and (with ``closest_only``) where the pair can be the closest of its configuration.

        Elsewhere the pair's lower bound stands: the minimum over pairs is exact when it is below
        ``cap``, and a valid lower bound otherwise. ``frames`` are the link boxes' rotations and
        centres from :meth:`_link_frames`. Also returns the GJK calls per configuration.

        GJK is warm-started from the pair's previous solution, but only within one trajectory
        (``owner (k,)``, the trajectory of each configuration; one trajectory when ``None``):
        each trajectory's calls run together and start from the same guess, so a trajectory's
        distances do not depend on which others share the batch (a batch split over workers
        gives the same bits).
        """
        k = frames[1].shape[0]
        lower, upper = self._bounds(frames) if bounds is None else bounds
        if lower.shape[1] == 0:
            return lower, np.zeros(k, int)
        limit = np.minimum(upper.min(axis=1), cap) if closest_only else cap
        # GJK only where the bounds leave the pair undecided (and it could be the closest).
        rows, pairs = np.nonzero((lower <= limit[:, None]) & (upper > lower))
        if owner is not None:
            order = np.argsort(owner[rows], kind="stable")
            rows, pairs = rows[order], pairs[order]
            whose = owner[rows].tolist()
        else:
            whose = [0] * rows.size
        value = lower.copy()
        res = coal.DistanceResult()
        n_obs = len(self.parts)
        n_link_obs = len(self.links) * n_obs
        rot, centre = frames
        started: dict[int, int] = {}  # pair -> the trajectory its request's guess comes from
        for i, p, w in zip(rows.tolist(), pairs.tolist(), whose):
            if p < n_link_obs:
                b, o = divmod(p, n_obs)
                request = self._requests[b][o]
            else:
                s = p - n_link_obs
                request = self._self_requests[s]
            if started.get(p) != w:
                started[p] = w
                request.cached_gjk_guess = _GUESS
                request.cached_support_func_guess = _SUPPORT_GUESS
            res.clear()
            if p < n_link_obs:
                pose = coal.Transform3s(rot[i, b], centre[i, b])
                value[i, p] = self._pairs[b][o](pose, self._obs_tf[o], request, res)
            else:
                a, b = self.self_pairs[s]
                pose_a = coal.Transform3s(rot[i, a], centre[i, a])
                pose_b = coal.Transform3s(rot[i, b], centre[i, b])
                value[i, p] = 0.5 * self._self_compute[s](pose_a, pose_b, request, res)
            request.updateGuess(res)
        return value, np.bincount(rows, minlength=k)

    def self_distances(self, Q: object) -> np.ndarray:
        """Smallest distance between non-neighbouring link boxes, ``(k,)`` m (``inf`` when
        self-collision checking is off)."""
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.robot.dof:
            raise InvalidInput(f"Q must have shape (k, {self.robot.dof}) but has shape {Q.shape}")
        if not self.self_pairs or Q.shape[0] == 0:
            return np.full(Q.shape[0], np.inf)
        value, _ = self._pair_distances(self._link_frames(Q), np.full(Q.shape[0], np.inf))
        return 2.0 * value[:, len(self.links) * len(self.parts) :].min(axis=1)

    def _gjk(
        self, frames: tuple[np.ndarray, np.ndarray], i: int, b: int, o: int
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """Distance, witness points on the link and the obstacle, and the normal of one pair,
        from a precise GJK solve."""
        res = coal.DistanceResult()
        pose = coal.Transform3s(frames[0][i, b], frames[1][i, b])
        d = self._pairs[b][o](pose, self._obs_tf[o], _PRECISE, res)
        if not abs(d) < _IMPLAUSIBLE:
            # A failed solve (coal reports -DBL_MAX): the default tolerances instead.
            res.clear()
            d = self._pairs[b][o](pose, self._obs_tf[o], coal.DistanceRequest(), res)
            if not abs(d) < _IMPLAUSIBLE:
                raise PlanningFailed(
                    f"coal failed on link {self.links[b].name!r} and obstacle part {o} "
                    f"(distance {d})"
                )
        return float(d), res.getNearestPoint1(), res.getNearestPoint2(), res.normal

    def pair(self, q: object, link: int, part: int) -> PairDistance:
        """Signed distance between link box ``link`` and obstacle part ``part`` at ``q (dof,)``,
        with the witness points and the unit normal from the link toward the obstacle."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.robot.dof,):
            raise InvalidInput(f"q must have shape ({self.robot.dof},) but has shape {q.shape}")
        self._check_pair(link, part)
        return PairDistance(*self._gjk(self._link_frames(q[None]), 0, link, part))

    def _check_pair(self, link: int, part: int) -> None:
        if not (0 <= link < len(self.links) and 0 <= part < len(self.parts)):
            raise InvalidInput(
                f"pair ({link}, {part}) out of range: {len(self.links)} links and "
                f"{len(self.parts)} obstacle parts"
            )

    def pair_batch(
        self, Q: object, pairs: Sequence[tuple[int, int]]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`pair` for many configurations at once: the signed distance ``(K,)``, the
        witness point on the link ``(K, 3)`` and the unit normal ``(K, 3)`` of the pair
        ``pairs[k] = (link, part)`` at ``Q[k]`` (``Q (K, dof)``, rad).

        The link frames of all ``K`` configurations come from one batch kinematics call (per
        configuration, that call costs more than the GJK solve)."""
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.robot.dof or Q.shape[0] != len(pairs):
            raise InvalidInput(
                f"Q must have shape ({len(pairs)}, {self.robot.dof}), one configuration per "
                f"pair, but has shape {Q.shape}"
            )
        for link, part in pairs:
            self._check_pair(link, part)
        distance = np.zeros(len(pairs))
        point, normal = np.zeros((len(pairs), 3)), np.zeros((len(pairs), 3))
        if not pairs:
            return distance, point, normal
        frames = self._link_frames(Q)
        for k, (link, part) in enumerate(pairs):
            distance[k], point[k], _, normal[k] = self._gjk(frames, k, link, part)
        return distance, point, normal

    def pair_profiles(self, coeffs: np.ndarray, spacing: float, cap: float) -> Profiles:
        """Every link-obstacle pair's distance at samples of one trajectory's whole motion.

        ``coeffs`` ``(S, 6, dof)`` are the trajectory's span coefficients; consecutive samples
        are at most ``spacing`` metres of arm motion apart (the bound of :meth:`clearance`).
        Distances are exact (GJK) where they can be below ``cap`` (m); elsewhere a lower bound
        above ``cap`` stands.
        """
        if not (np.isfinite(spacing) and spacing > 0):
            raise InvalidInput(f"spacing must be a positive distance in metres, got {spacing}")
        coeffs = coeffs[None]
        n_spans = coeffs.shape[1]
        count = np.maximum(np.ceil(self._travel(coeffs)[0] / spacing).astype(int), 1)
        span = np.repeat(np.arange(n_spans), count)
        x = np.concatenate([np.arange(c) / c for c in count])
        span, x = np.append(span, n_spans - 1), np.append(x, 1.0)
        frames = self._link_frames(self._positions(coeffs, np.zeros(span.size, int), span, x))
        value, _ = self._pair_distances(frames, np.full(span.size, cap), closest_only=False)
        shape = (span.size, len(self.links), len(self.parts))
        # Self-collision pairs follow the link-obstacle ones: not wanted here.
        return Profiles(span, x, value[:, : shape[1] * shape[2]].reshape(shape))

    # ------------------------------------------------------------------ over the motion

    def clearance(
        self, coeffs: np.ndarray, spans: np.ndarray, stop_above: float | np.ndarray = np.inf
    ) -> Clearance:
        """Certified clearance of a batch of piecewise-quintic trajectories.

        Parameters
        ----------
        coeffs : (m, S, 6, dof)
            Local Taylor coefficients per span (:func:`hybridplan.spline.build_batch`).
        spans : (m, S)
            Span lengths (s), for the reported times only: clearance is a property of the
            geometric path, which uniform time scaling leaves unchanged.
        stop_above : float or (m,)
            An interval is no longer refined once its bound exceeds this (the swarm only needs
            to know that a trajectory clears the margin). ``inf`` refines every interval that
            could hold the minimum down to ``resolution``.
        """
        m, n_spans = coeffs.shape[:2]
        stop_above = np.broadcast_to(np.asarray(stop_above, float), (m,))
        travel = self._travel(coeffs)  # (m, S): no point of the arm moves farther per span
        count = np.ceil(travel / (_FIRST_GRID * self.resolution)).astype(int)
        count = np.clip(count, 1, _FIRST_GRID_MAX)
        # First grid: count + 1 points per span (the span ends are shared, evaluated twice).
        cand = np.repeat(np.repeat(np.arange(m), n_spans), (count + 1).ravel())
        span = np.repeat(np.tile(np.arange(n_spans), m), (count + 1).ravel())
        start = np.concatenate([[0], np.cumsum(count.ravel() + 1)[:-1]])
        step = np.repeat(np.arange(count.size), (count + 1).ravel())
        x = (np.arange(cand.size) - start[step]) / count.ravel()[step]
        # The lower bounds settle most intervals of the first grid; exact distances are computed
        # only at the ends of the others: those whose bound falls below the stop level or below
        # the trajectory's smallest upper bound (where its minimum may lie).
        frames = self._link_frames(self._positions(coeffs, cand, span, x))
        lower, upper = self._bounds(frames)
        lb = lower.min(axis=1, initial=np.inf)
        cap = np.full(m, np.inf)
        np.minimum.at(cap, cand, upper.min(axis=1, initial=np.inf))
        cap = np.minimum(cap, stop_above)
        same = np.flatnonzero(step[:-1] == step[1:])
        ic, js, x0, x1 = cand[same], span[same], x[same], x[same + 1]
        motion = self._motion(coeffs, ic, js, x0, x1)
        loose = 0.5 * (lb[same] + lb[same + 1] - motion) <= cap[ic]
        needed = np.zeros(x.size, bool)
        needed[same[loose]] = True
        needed[same[loose] + 1] = True
        state = _Search(m)
        dist = lb.copy()
        pick = np.flatnonzero(needed)
        if pick.size:
            sub = (frames[0][pick], frames[1][pick])
            subbounds = (lower[pick], upper[pick])
            # Exact only below the level that could decide the certificate of a neighbour.
            reach = np.zeros(m)
            np.maximum.at(reach, ic, motion)
            dist[pick] = self._sample(
                coeffs, cand[pick], span[pick], x[pick], cap + reach, state, sub, subbounds
            )
        d0, d1 = dist[same], dist[same + 1]
        certified = np.full(m, np.inf)
        best = state.best
        while ic.size:
            bound = 0.5 * (d0 + d1 - motion)
            # Settled: the bound clears the stop level, cannot beat the best sample (so it does
            # not decide the minimum), or the interval is already as fine as the resolution; or a
            # sample of the trajectory is already below a finite stop level.
            settled = (bound > stop_above[ic]) | (bound >= best[ic]) | (motion <= self.resolution)
            settled |= np.isfinite(stop_above[ic]) & (best[ic] <= stop_above[ic])
            np.minimum.at(certified, ic[settled], bound[settled])
            keep = ~settled
            ic, js, x0, x1, d0, d1 = (v[keep] for v in (ic, js, x0, x1, d0, d1))
            if ic.size:
                xm = 0.5 * (x0 + x1)
                dm = self._sample(coeffs, ic, js, xm, best, state)
                ic, js = np.concatenate([ic, ic]), np.concatenate([js, js])
                x0, x1 = np.concatenate([x0, xm]), np.concatenate([xm, x1])
                d0, d1 = np.concatenate([d0, dm]), np.concatenate([dm, d1])
                motion = self._motion(coeffs, ic, js, x0, x1)
        times = np.concatenate([np.zeros((m, 1)), np.cumsum(spans, axis=1)], axis=1)
        rows = np.arange(m)
        when = times[rows, state.span] + state.x * spans[rows, np.minimum(state.span, n_spans - 1)]
        return Clearance(np.minimum(certified, best), best, when, state.samples, state.gjk)

    def _travel(self, coeffs: np.ndarray) -> np.ndarray:
        """``(m, S)`` bound on how far any point of the arm moves within each span (m):
        ``sum_j max |dq_j/dx| R_j`` with the derivative bounded by its Bernstein hull."""
        local = np.ascontiguousarray(np.moveaxis(coeffs, 2, -1))  # (m, S, dof, 6)
        rate = derivative_coeffs(local, 1) @ _BERNSTEIN_4  # (m, S, dof, 5)
        return np.abs(rate).max(axis=-1) @ self.lever_arms

    def _motion(
        self, coeffs: np.ndarray, cand: np.ndarray, span: np.ndarray, x0: np.ndarray, x1: np.ndarray
    ) -> np.ndarray:
        """Bound on how far any point of the arm moves between ``x0`` and ``x1`` of a span:
        ``sum_j max |dq_j/du| R_j`` over the sub-interval (``u`` in ``[0, 1]``), with the
        derivative bounded by the Bernstein hull of its restriction to that sub-interval, which
        tightens as intervals shrink."""
        c = np.moveaxis(coeffs[cand, span], 1, -1)  # (p, dof, 6)
        v = derivative_coeffs(c, 1)  # (p, dof, 5): dq/dx
        # Taylor shift to x0 (repeated synthetic division), then scale to the sub-interval.
        a = v.copy()
        shift = x0[:, None]
        for i in range(4):
            for k in range(3, i - 1, -1):
                a[..., k] = a[..., k] + shift * a[..., k + 1]
        width = (x1 - x0)[:, None]
        power = width.copy()
        for r in range(5):
            a[..., r] = a[..., r] * power
            power = power * width
        hull = np.abs(a @ _BERNSTEIN_4).max(axis=-1)  # (p, dof): max |dq/du| on the interval
        return hull @ self.lever_arms

    @staticmethod
    def _positions(
        coeffs: np.ndarray, cand: np.ndarray, span: np.ndarray, x: np.ndarray
    ) -> np.ndarray:
        """Joint positions ``(p, dof)`` of trajectories ``cand`` on spans ``span`` at local
        coordinates ``x`` in ``[0, 1]`` (all ``(p,)``)."""
        c = coeffs[cand, span]  # (p, 6, dof)
        q = c[:, 5]
        for r in range(4, -1, -1):
            q = q * x[:, None] + c[:, r]
        return q

    def _sample(
        self,
        coeffs: np.ndarray,
        cand: np.ndarray,
        span: np.ndarray,
        x: np.ndarray,
        cap: np.ndarray,
        state: _Search,
        frames: tuple[np.ndarray, np.ndarray] | None = None,
        bounds: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Distances at the points ``(cand, span, x)``, exact below ``cap[cand]``; records the
        best sample of each trajectory in ``state``. ``frames``/``bounds`` may be passed when
        already computed for these points."""
        if frames is None:
            frames = self._link_frames(self._positions(coeffs, cand, span, x))
        value, calls = self._pair_distances(frames, cap[cand], bounds, owner=cand)
        d = value.min(axis=1, initial=np.inf)
        np.add.at(state.samples, cand, 1)
        np.add.at(state.gjk, cand, calls)
        order = np.lexsort((d, cand))
        first = order[np.r_[True, cand[order][1:] != cand[order][:-1]]]
        first = first[d[first] < state.best[cand[first]]]
        state.best[cand[first]] = d[first]
        state.span[cand[first]] = span[first]
        state.x[cand[first]] = x[first]
        return d


class _Search:
    """Per-trajectory bookkeeping of :meth:`CollisionChecker.clearance`."""

    def __init__(self, m: int) -> None:
        self.best = np.full(m, np.inf)
        self.span = np.zeros(m, int)
        self.x = np.zeros(m)
        self.samples = np.zeros(m, int)
        self.gjk = np.zeros(m, int)
