"""The joints a robot may have: revolute, continuous or prismatic, about any axis.

A configuration is one number per joint (radians for revolute and continuous joints, metres for
prismatic ones). Pinocchio stores a continuous joint (an unbounded revolute joint) as the cosine
and sine of its angle (``nq = 2``, ``nv = 1``); :func:`to_pinocchio` makes that vector from
ours. Each joint's motion is a rotation about, or a translation along, a unit axis of its own
frame: one of x, y, z (the batched kinematics then turns two columns into each other) or any
other direction (Rodrigues' formula).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput

_ALIGNED = {"X": 0, "Y": 1, "Z": 2}


@dataclass(frozen=True)
class JointAxis:
    """The motion of one 1-DoF joint in its own frame.

    ``kind`` is ``"R"`` (revolute or continuous) or ``"P"`` (prismatic); ``axis`` the unit
    direction ``(3,)``; ``aligned`` its index when it is x, y or z (``None`` otherwise);
    ``continuous`` whether the angle is unbounded (Pinocchio's cos/sin pair); ``index_q`` where
    the joint's coordinates start in Pinocchio's configuration vector.
    """

    kind: str
    axis: np.ndarray
    aligned: int | None
    continuous: bool
    index_q: int


def joint_axes(model: pin.Model, robot: str) -> tuple[JointAxis, ...]:
    """One :class:`JointAxis` per joint of ``model`` (``robot`` names it in errors), or
    :class:`InvalidInput` naming the first joint that is not revolute, continuous or prismatic
    or that breaks the serial chain."""
    out = []
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        name = joint.shortname()  # e.g. JointModelRZ, JointModelRUBX, JointModelPrismaticUnaligned
        kind = _kind(name)
        if kind is None:
            raise InvalidInput(
                f"robot {robot}: joint {model.names[jid]!r} is a {name} ({joint.nq} coordinates, "
                f"{joint.nv} velocities); hybridplan supports revolute, continuous and prismatic "
                "joints (lock the others: Robot.from_urdf(..., lock={name: value}))"
            )
        if model.parents[jid] != jid - 1:
            parent = model.names[model.parents[jid]]
            raise InvalidInput(
                f"robot {robot}: joint {model.names[jid]!r} hangs from {parent!r}, not from the "
                f"joint before it ({model.names[jid - 1]!r}); only serial chains are supported "
                "(lock the joints of the other branches)"
            )
        suffix = name.removeprefix("JointModel")
        if suffix[-1] in _ALIGNED and "Unaligned" not in suffix:
            aligned: int | None = _ALIGNED[suffix[-1]]
            axis = np.eye(3)[aligned]
        else:
            # The motion subspace at rest: (linear, angular) velocity per unit joint rate in the
            # joint's frame (not every unaligned joint type shows its axis to Python).
            data = joint.createData()
            joint.calc(data, pin.neutral(model))
            motion = np.asarray(data.S, dtype=float).ravel()
            aligned = None
            axis = motion[:3] if kind == "P" else motion[3:]
            axis = axis / np.linalg.norm(axis)
            # An "unaligned" axis that is +x, +y or +z after all takes the fast path (a negative
            # one, such as the Panda's second finger along -y, does not).
            for i in range(3):
                if np.array_equal(axis, np.eye(3)[i]):
                    aligned = i
        axis.setflags(write=False)
        continuous = "UB" in suffix or "Unbounded" in suffix
        out.append(JointAxis(kind, axis, aligned, continuous, int(joint.idx_q)))
    return tuple(out)


def _kind(shortname: str) -> str | None:
    suffix = shortname.removeprefix("JointModel")
    if suffix in ("RevoluteUnaligned", "RevoluteUnboundedUnaligned"):
        return "R"
    if suffix == "PrismaticUnaligned":
        return "P"
    if suffix in ("RX", "RY", "RZ", "RUBX", "RUBY", "RUBZ"):
        return "R"
    if suffix in ("PX", "PY", "PZ"):
        return "P"
    return None


def to_pinocchio(joints: tuple[JointAxis, ...], nq: int, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration vector ``(nq,)`` of our configuration ``q`` ``(dof,)``: a
    continuous joint's angle becomes its cosine and sine."""
    out = np.empty(nq)
    for j, joint in enumerate(joints):
        if joint.continuous:
            out[joint.index_q] = np.cos(q[j])
            out[joint.index_q + 1] = np.sin(q[j])
        else:
            out[joint.index_q] = q[j]
    return out
