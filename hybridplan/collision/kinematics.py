"""Batched kinematics of the link boxes: joint frames, box frames and lever arms.

The collision certificate needs the poses of every link box at hundreds of thousands of
configurations per swarm iteration; Pinocchio's Python API evaluates one configuration per call,
so the product of the model's constant joint placements and the joint motions is written out
here (and checked against :meth:`Robot.forward_kinematics` in the tests), as one loop over the
configurations compiled with numba: over numpy arrays of configurations its 3 x 3 products
took a pass per entry and a fifth of a swarm run with obstacles.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from .._compiled import kernel_array
from ..robot import LinkBox, Robot


def pose_stack(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Homogeneous transforms ``(..., 4, 4)`` of rotations ``(..., 3, 3)`` and origins
    ``(..., 3)``."""
    out = np.zeros(R.shape[:-2] + (4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = p
    out[..., 3, 3] = 1.0
    return out


# Joint kinds of the compiled chain: revolute about an axis of its frame (x, y or z), revolute
# about another axis, prismatic.
_ALIGNED, _UNALIGNED, _PRISMATIC = 0, 1, 2


@dataclass(frozen=True)
class _Chain:
    """A robot's serial chain and link boxes as arrays for :func:`_chain_frames`."""

    rotation: np.ndarray  # (dof, 3, 3): the joints' constant placements in their parents
    translation: np.ndarray  # (dof, 3)
    kind: np.ndarray  # (dof,): _ALIGNED, _UNALIGNED or _PRISMATIC
    aligned: np.ndarray  # (dof,): the axis index where aligned, else -1
    axis: np.ndarray  # (dof, 3): unit axes in the joint frames
    carrier: np.ndarray  # (L,): the joint each box rides on
    box_rotation: np.ndarray  # (L, 3, 3): the boxes' placements on their joints
    box_translation: np.ndarray  # (L, 3)
    radius: np.ndarray  # (L,): the boxes' bounding radii

    @staticmethod
    @functools.lru_cache(maxsize=16)
    def of(robot: Robot, links: tuple[LinkBox, ...]) -> _Chain:
        """The arrays of ``robot`` and ``links``, kept for the last few pairs (both hash by
        identity, and the cache holds them): the refinement asks for frames thousands of times
        and gathering the placements from Pinocchio cost as much as the loop."""
        placements = [robot.model.jointPlacements[j + 1] for j in range(robot.dof)]
        kinds = [
            _PRISMATIC if j.kind == "P" else _ALIGNED if j.aligned is not None else _UNALIGNED
            for j in robot.joints
        ]
        return _Chain(
            np.array([p.rotation for p in placements], dtype=float).reshape(-1, 3, 3),
            np.array([p.translation for p in placements], dtype=float).reshape(-1, 3),
            np.array(kinds, dtype=np.int64),
            np.array([-1 if j.aligned is None else j.aligned for j in robot.joints], np.int64),
            np.array([j.axis for j in robot.joints], dtype=float).reshape(-1, 3),
            np.array([b.joint for b in links], dtype=np.int64),
            np.array([b.placement[:3, :3] for b in links], dtype=float).reshape(-1, 3, 3),
            np.array([b.placement[:3, 3] for b in links], dtype=float).reshape(-1, 3),
            np.array([b.bounding_radius for b in links], dtype=float),
        )


@dataclass(frozen=True)
class _Frames:
    """What :func:`_frames` computes for ``k`` configurations: the joint frames ``(k, dof, 3,
    3)`` and ``(k, dof, 3)``, the boxes' ``(k, L, 3, 3)`` and ``(k, L, 3)``, and (when asked)
    the boxes' axis distances ``(k, L, dof)``."""

    joint_rot: np.ndarray
    joint_origin: np.ndarray
    box_rot: np.ndarray
    box_centre: np.ndarray
    axis: np.ndarray


def _frames(
    robot: Robot,
    links: Sequence[LinkBox],
    Q: np.ndarray,
    arms: np.ndarray | None = None,
) -> _Frames:
    """Joint and box frames of configurations ``Q (k, dof)``; with the lever arms ``arms (L,
    dof)``, the boxes' axis distances too (:func:`axis_distances`)."""
    chain = _Chain.of(robot, tuple(links))
    Q = kernel_array(Q)
    k, dof, n_links = Q.shape[0], robot.dof, len(links)
    out = _Frames(
        np.empty((k, dof, 3, 3)),
        np.empty((k, dof, 3)),
        np.empty((k, n_links, 3, 3)),
        np.empty((k, n_links, 3)),
        np.empty((k, n_links, dof) if arms is not None else (0, n_links, dof)),
    )
    _chain_frames(
        Q,
        chain.rotation,
        chain.translation,
        chain.kind,
        chain.aligned,
        chain.axis,
        chain.carrier,
        chain.box_rotation,
        chain.box_translation,
        chain.radius,
        np.zeros((n_links, dof)) if arms is None else kernel_array(arms),
        arms is not None,
        out.joint_rot,
        out.joint_origin,
        out.box_rot,
        out.box_centre,
        out.axis,
    )
    return out


@njit(cache=True)
def _world_axis(R: np.ndarray, aligned: int, v: np.ndarray, out: np.ndarray) -> None:
    """A joint's axis in the world into ``out`` ``(3,)``: column ``aligned`` of its frame's
    rotation ``R``, or ``R v`` for the unit axis ``v`` of its frame (``aligned`` -1)."""
    for a in range(3):
        if aligned >= 0:
            out[a] = R[a, aligned]
        else:
            out[a] = R[a, 0] * v[0] + R[a, 1] * v[1] + R[a, 2] * v[2]


@njit(cache=True)
def _chain_frames(
    Q: np.ndarray,
    rotation: np.ndarray,
    translation: np.ndarray,
    kind: np.ndarray,
    aligned: np.ndarray,
    axis: np.ndarray,
    carrier: np.ndarray,
    box_rotation: np.ndarray,
    box_translation: np.ndarray,
    radius: np.ndarray,
    arms: np.ndarray,
    with_axis: bool,
    joint_rot: np.ndarray,
    joint_origin: np.ndarray,
    box_rot: np.ndarray,
    box_centre: np.ndarray,
    axis_out: np.ndarray,
) -> None:
    """:func:`_frames`, one configuration at a time: the product of the constant placements and
    the joint motions down the chain, then each box's placement on its joint frame, then each
    box's distance from the axes of the revolute joints that carry it."""
    dof, n_links = rotation.shape[0], carrier.shape[0]
    eye, zero = np.eye(3), np.zeros(3)  # the base frame
    direction = np.empty(3)
    turn = np.empty((3, 3))
    M = np.empty((3, 3))
    for i in range(Q.shape[0]):
        for j in range(dof):
            # The parent's frame times the joint's placement, written in place of the joint's.
            Rp = eye if j == 0 else joint_rot[i, j - 1]
            pp = zero if j == 0 else joint_origin[i, j - 1]
            R, p = joint_rot[i, j], joint_origin[i, j]
            for a in range(3):
                p[a] = pp[a] + (
                    Rp[a, 0] * translation[j, 0]
                    + Rp[a, 1] * translation[j, 1]
                    + Rp[a, 2] * translation[j, 2]
                )
                for c in range(3):
                    R[a, c] = (
                        Rp[a, 0] * rotation[j, 0, c]
                        + Rp[a, 1] * rotation[j, 1, c]
                        + Rp[a, 2] * rotation[j, 2, c]
                    )
            q = Q[i, j]
            if kind[j] == _PRISMATIC:
                _world_axis(R, aligned[j], axis[j], direction)
                for a in range(3):
                    p[a] += direction[a] * q
            elif kind[j] == _ALIGNED:
                # Rotation about local axis e: the two other columns turn into each other.
                e = aligned[j]
                b0, b1 = (e + 1) % 3, (e + 2) % 3
                cos, sin = np.cos(q), np.sin(q)
                for a in range(3):
                    ra, rb = R[a, b0], R[a, b1]
                    R[a, b0] = cos * ra + sin * rb
                    R[a, b1] = cos * rb - sin * ra
            else:
                # Rodrigues: cos I + sin [u]x + (1 - cos) u u^T, multiplied on the right.
                u = axis[j]
                cos, sin = np.cos(q), np.sin(q)
                for a in range(3):
                    for c in range(3):
                        turn[a, c] = (1.0 - cos) * u[a] * u[c] + (cos if a == c else 0.0)
                turn[0, 1] -= sin * u[2]
                turn[0, 2] += sin * u[1]
                turn[1, 0] += sin * u[2]
                turn[1, 2] -= sin * u[0]
                turn[2, 0] -= sin * u[1]
                turn[2, 1] += sin * u[0]
                for a in range(3):
                    for c in range(3):
                        M[a, c] = R[a, 0] * turn[0, c] + R[a, 1] * turn[1, c] + R[a, 2] * turn[2, c]
                for a in range(3):
                    for c in range(3):
                        R[a, c] = M[a, c]
        for b in range(n_links):
            Rj, pj = joint_rot[i, carrier[b]], joint_origin[i, carrier[b]]
            for a in range(3):
                for c in range(3):
                    box_rot[i, b, a, c] = (
                        Rj[a, 0] * box_rotation[b, 0, c]
                        + Rj[a, 1] * box_rotation[b, 1, c]
                        + Rj[a, 2] * box_rotation[b, 2, c]
                    )
                box_centre[i, b, a] = pj[a] + (
                    Rj[a, 0] * box_translation[b, 0]
                    + Rj[a, 1] * box_translation[b, 1]
                    + Rj[a, 2] * box_translation[b, 2]
                )
        if not with_axis:
            continue
        for b in range(n_links):
            for j in range(dof):
                axis_out[i, b, j] = arms[b, j]
                if kind[j] == _PRISMATIC or carrier[b] < j:
                    continue
                _world_axis(joint_rot[i, j], aligned[j], axis[j], direction)
                along, square = 0.0, 0.0
                for a in range(3):
                    rel = box_centre[i, b, a] - joint_origin[i, j, a]
                    along += rel * direction[a]
                    square += rel * rel
                off = np.sqrt(max(square - along * along, 0.0)) + radius[b]
                axis_out[i, b, j] = min(off, arms[b, j])


def joint_frames(robot: Robot, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``(k, dof, 3, 3)`` and origins ``(k, dof, 3)`` of the joint frames for
    configurations ``Q (k, dof)``.

    The product of the model's constant joint placements and the joint motions, compiled over
    configurations (see the module docstring for why it is written by hand).
    """
    out = _frames(robot, (), Q)
    return out.joint_rot, out.joint_origin


def joint_poses(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """World poses of the joint frames for configurations ``Q (k, dof)``: ``(k, dof, 4, 4)``."""
    return pose_stack(*joint_frames(robot, Q))


def link_frames(
    robot: Robot, links: Sequence[LinkBox], Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``(k, L, 3, 3)`` and centres ``(k, L, 3)`` of the link boxes ``links`` for
    configurations ``Q (k, dof)``."""
    out = _frames(robot, links, Q)
    return out.box_rot, out.box_centre


def frames_and_joints(
    robot: Robot, links: Sequence[LinkBox], Q: np.ndarray
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """:func:`link_frames` and :func:`joint_frames` of ``Q`` from one pass of the kinematics."""
    out = _frames(robot, links, Q)
    return (out.box_rot, out.box_centre), (out.joint_rot, out.joint_origin)


def link_lever_arms(robot: Robot, links: Sequence[LinkBox]) -> np.ndarray:
    """``R_lj`` ``(L, dof)``: an upper bound, valid in every configuration, on the distance from
    joint ``j``'s origin to any point of box ``l`` (0 where joint ``j`` does not move the box, 1
    for prismatic joints, whose motion moves every carried point at the joint's own speed)."""
    poses = joint_poses(robot, np.zeros((1, robot.dof)))[0]
    origins = poses[:, :3, 3]
    kinds = [joint.kind for joint in robot.joints]
    # Distances between consecutive joint origins are constant along a chain of revolute joints
    # (a prismatic joint changes them: its stroke is bounded by the position limits).
    step = np.linalg.norm(np.diff(origins, axis=0), axis=1)
    for j, kind in enumerate(kinds[1:], start=1):
        if kind == "P":
            stroke = np.max(np.abs(robot.position_limits[j]))
            step[j - 1] += stroke
    out = np.zeros((len(links), robot.dof))
    for i, box in enumerate(links):
        for j in range(box.joint + 1):
            if kinds[j] == "P":
                out[i, j] = 1.0
                continue
            reach = step[j : box.joint].sum() + np.linalg.norm(box.placement[:3, 3])
            out[i, j] = reach + box.bounding_radius
    return out


def lever_arms(robot: Robot, links: Sequence[LinkBox]) -> np.ndarray:
    """``R_j`` ``(dof,)``: an upper bound, valid in every configuration, on the distance from
    joint ``j``'s origin to any point of the boxes it moves (the largest of
    :func:`link_lever_arms` over the boxes)."""
    return link_lever_arms(robot, links).max(axis=0, initial=0.0)


def axis_distances(
    robot: Robot, links: Sequence[LinkBox], arms: np.ndarray, Q: np.ndarray
) -> tuple[tuple[np.ndarray, np.ndarray], np.ndarray]:
    """:func:`link_frames` and, per box ``l`` and revolute joint ``j`` moving it, a bound on the
    distance from the joint's axis to any point of the box, ``A (k, L, dof)``: the distance of
    the box centre from the axis plus the box's bounding radius, never more than the
    configuration-free lever arms ``arms`` (:func:`link_lever_arms`, which ``A`` holds for the
    other joints).

    A revolute joint turning at ``dq_j/dt`` moves a point at ``|dq_j/dt|`` times its distance
    from the axis, so these are the lever arms of the configuration, 2-3 times tighter than the
    configuration-free ones on the PUMA 560's paths."""
    out = _frames(robot, links, Q, arms)
    return (out.box_rot, out.box_centre), out.axis
