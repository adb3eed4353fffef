"""Batched kinematics of the link boxes: joint frames, box frames and lever arms, vectorised.

The collision certificate needs the poses of every link box at hundreds of thousands of
configurations per swarm iteration; Pinocchio's Python API evaluates one configuration per call,
so the product of the model's constant joint placements and the joint motions is written out
here over whole batches (and checked against :meth:`Robot.forward_kinematics` in the tests).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..robot import LinkBox, Robot
from ..robot.joints import JointAxis, rotation_about


def _world_axis(R: np.ndarray, joint: JointAxis) -> np.ndarray:
    """The joint's axis in the world ``(3, k)``, given its frame's rotations ``R (3, 3, k)``."""
    if joint.aligned is not None:
        return R[:, joint.aligned]
    return _apply(R, joint.axis)


def _right_multiply(R: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``R @ M`` for rotations ``R (3, 3, k)`` (configurations last) and one ``M (3, 3)``."""
    return (
        R[:, 0:1] * M[0][None, :, None]
        + R[:, 1:2] * M[1][None, :, None]
        + R[:, 2:3] * M[2][None, :, None]
    )


def _apply(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R @ v`` for rotations ``R (3, 3, k)`` and one vector ``v (3,)``: ``(3, k)``."""
    return R[:, 0] * v[0] + R[:, 1] * v[1] + R[:, 2] * v[2]


def pose_stack(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Homogeneous transforms ``(..., 4, 4)`` of rotations ``(..., 3, 3)`` and origins
    ``(..., 3)``."""
    out = np.zeros(R.shape[:-2] + (4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = p
    out[..., 3, 3] = 1.0
    return out


def joint_frames(robot: Robot, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``(k, dof, 3, 3)`` and origins ``(k, dof, 3)`` of the joint frames for
    configurations ``Q (k, dof)``.

    The product of the model's constant joint placements and the joint motions, vectorised over
    configurations (see the module docstring for why it is written by hand).
    """
    rots, origins = _joint_frames(robot, Q)
    return np.moveaxis(rots, -1, 0), np.moveaxis(origins, -1, 0)


def _joint_frames(robot: Robot, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`joint_frames` with the configurations last: ``(dof, 3, 3, k)`` and
    ``(dof, 3, k)``. Every product then runs over contiguous rows of ``k`` numbers, two to
    three times faster than over stacks of 3 x 3 matrices (measured)."""
    k = Q.shape[0]
    rots = np.empty((robot.dof, 3, 3, k))
    origins = np.empty((robot.dof, 3, k))
    R = np.broadcast_to(np.eye(3)[:, :, None], (3, 3, k))
    p = np.zeros((3, k))
    for j, joint in enumerate(robot.joints):
        placement = robot.model.jointPlacements[j + 1]
        p = p + _apply(R, placement.translation)
        R = _right_multiply(R, placement.rotation)
        q = Q[:, j]
        if joint.kind == "P":
            p = p + _world_axis(R, joint) * q
        elif joint.aligned is not None:
            # Rotation about local axis e: the two other columns turn into each other.
            axis = joint.aligned
            a, b = [(1, 2), (2, 0), (0, 1)][axis]
            c, s = np.cos(q), np.sin(q)
            turned = np.empty_like(R)
            turned[:, axis] = R[:, axis]
            turned[:, a] = c * R[:, a] + s * R[:, b]
            turned[:, b] = c * R[:, b] - s * R[:, a]
            R = turned
        else:
            R = np.einsum("abk,bck->ack", R, rotation_about(joint.axis, q))
        rots[j] = R
        origins[j] = p
    return rots, origins


def joint_poses(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """World poses of the joint frames for configurations ``Q (k, dof)``: ``(k, dof, 4, 4)``."""
    return pose_stack(*joint_frames(robot, Q))


def link_frames(
    robot: Robot, links: Sequence[LinkBox], Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``(k, L, 3, 3)`` and centres ``(k, L, 3)`` of the link boxes ``links`` for
    configurations ``Q (k, dof)``."""
    return _stacked(*_box_frames(*_joint_frames(robot, Q), links))


def _box_frames(
    rots: np.ndarray, origins: np.ndarray, links: Sequence[LinkBox]
) -> tuple[np.ndarray, np.ndarray]:
    """The boxes' rotations ``(L, 3, 3, k)`` and centres ``(L, 3, k)``, configurations last:
    each box's joint frame times its placement, for all boxes at once (the same products, in
    the same order, as :func:`_right_multiply` and :func:`_apply` per box)."""
    k = rots.shape[-1]
    if not links:
        return np.zeros((0, 3, 3, k)), np.zeros((0, 3, k))
    carrier = [box.joint for box in links]
    Rj = rots[carrier]  # (L, 3, 3, k)
    M = np.stack([box.placement[:3, :3] for box in links])  # (L, 3, 3)
    t = np.stack([box.placement[:3, 3] for box in links])  # (L, 3)
    R = (
        Rj[:, :, 0:1] * M[:, None, 0, :, None]
        + Rj[:, :, 1:2] * M[:, None, 1, :, None]
        + Rj[:, :, 2:3] * M[:, None, 2, :, None]
    )
    p = origins[carrier] + (
        Rj[:, :, 0] * t[:, None, 0, None]
        + Rj[:, :, 1] * t[:, None, 1, None]
        + Rj[:, :, 2] * t[:, None, 2, None]
    )
    return R, p


def frames_and_joints(
    robot: Robot, links: Sequence[LinkBox], Q: np.ndarray
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """:func:`link_frames` and :func:`joint_frames` of ``Q`` from one pass of the kinematics."""
    rots, origins = _joint_frames(robot, Q)
    boxes = _stacked(*_box_frames(rots, origins, links))
    return boxes, (np.moveaxis(rots, -1, 0), np.moveaxis(origins, -1, 0))


def _stacked(R: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The boxes' frames as ``(k, L, 3, 3)`` and ``(k, L, 3)``, configurations first."""
    return (
        np.ascontiguousarray(np.moveaxis(R, -1, 0)),
        np.ascontiguousarray(np.moveaxis(p, -1, 0)),
    )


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
    rots, origins = _joint_frames(robot, Q)
    R, p = _box_frames(rots, origins, links)
    out = np.empty((Q.shape[0], len(links), robot.dof))
    out[:] = arms
    if not links:
        return _stacked(R, p), out
    centres = p  # (L, 3, k)
    carrier = np.array([box.joint for box in links])
    radius = np.array([box.bounding_radius for box in links])[:, None]
    for j, joint in enumerate(robot.joints):
        if joint.kind != "R":
            continue
        moved = np.flatnonzero(carrier >= j)  # the boxes joint j carries, all at once
        direction, origin = _world_axis(rots[j], joint), origins[j]  # (3, k) each
        rel = centres[moved] - origin  # (n, 3, k)
        r0, r1, r2 = rel[:, 0], rel[:, 1], rel[:, 2]
        along = r0 * direction[0] + r1 * direction[1] + r2 * direction[2]
        square = r0 * r0 + r1 * r1 + r2 * r2 - along * along
        off = np.sqrt(np.maximum(square, 0.0)) + radius[moved]
        out[:, moved, j] = np.minimum(off, arms[moved, j][:, None]).T
    return _stacked(R, p), out
