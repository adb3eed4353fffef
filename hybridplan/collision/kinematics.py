"""Batched kinematics of the link boxes: joint frames, box frames and lever arms, vectorised.

The collision certificate needs the poses of every link box at hundreds of thousands of
configurations per swarm iteration; Pinocchio's Python API evaluates one configuration per call,
so the product of the model's constant joint placements and the joint motions is written out
here over whole batches (and checked against :meth:`Robot.forward_kinematics` in the tests).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InvalidInput
from ..robot import LinkBox, Robot

_AXES = {"X": 0, "Y": 1, "Z": 2}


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
    return pose_stack(*joint_frames(robot, Q))


def link_frames(
    robot: Robot, links: Sequence[LinkBox], Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rotations ``(k, L, 3, 3)`` and centres ``(k, L, 3)`` of the link boxes ``links`` for
    configurations ``Q (k, dof)``."""
    return _box_frames(*joint_frames(robot, Q), links, Q.shape[0])


def _box_frames(
    rots: np.ndarray, origins: np.ndarray, links: Sequence[LinkBox], k: int
) -> tuple[np.ndarray, np.ndarray]:
    R = np.empty((k, len(links), 3, 3))
    p = np.empty((k, len(links), 3))
    for i, box in enumerate(links):
        Rj = rots[:, box.joint]
        R[:, i] = _right_multiply(Rj, box.placement[:3, :3])
        p[:, i] = origins[:, box.joint] + _apply(Rj, box.placement[:3, 3])
    return R, p


def link_lever_arms(robot: Robot, links: Sequence[LinkBox]) -> np.ndarray:
    """``R_lj`` ``(L, dof)``: an upper bound, valid in every configuration, on the distance from
    joint ``j``'s origin to any point of box ``l`` (0 where joint ``j`` does not move the box, 1
    for prismatic joints, whose motion moves every carried point at the joint's own speed)."""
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
    out = np.zeros((len(links), robot.dof))
    for i, box in enumerate(links):
        for j in range(box.joint + 1):
            if kinds[j][0] == "P":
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
    rots, origins = joint_frames(robot, Q)
    R, p = _box_frames(rots, origins, links, Q.shape[0])
    out = np.broadcast_to(arms, (Q.shape[0],) + arms.shape).copy()
    for j, (kind, axis) in enumerate(_joint_kinds(robot)):
        carried = [i for i, box in enumerate(links) if box.joint >= j]
        if kind != "R" or not carried:
            continue
        rel = p[:, carried] - origins[:, j, None]  # (k, C, 3)
        along = np.einsum("kci,ki->kc", rel, rots[:, j, :, axis])
        off = np.sqrt(np.maximum(np.einsum("kci,kci->kc", rel, rel) - along**2, 0.0))
        radius = np.array([links[i].bounding_radius for i in carried])
        out[:, carried, j] = np.minimum(off + radius, arms[carried, j])
    return (R, p), out
