"""The robot interface the planner uses: a thin wrapper of a :class:`pinocchio.Model`.

Only serial chains of 1-DoF joints (revolute, continuous or prismatic, about any axis:
:mod:`.joints`) are supported, so a configuration is a plain vector ``q`` of shape ``(dof,)`` in
radians (metres for prismatic joints; a continuous joint's angle, not its cosine and sine). A robot
carries the boxes enclosing its moving links (:attr:`Robot.links`), the geometry the collision
checker measures distances from.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable, Mapping, Sequence
from os import PathLike

import numpy as np
import pinocchio as pin

from .._validation import as_float_array
from ..errors import InvalidInput
from ._native import native_stderr, quoted
from .joints import JointAxis, joint_axes, to_pinocchio
from .links import LinkBox
from .locking import locked_model, mimic_joints
from .srdf import disabled_pairs

__all__ = ["Robot"]

TOOL_FRAME = "tool"


class Robot:
    """A kinematic model with a reusable :class:`pinocchio.Data`.

    Parameters
    ----------
    model : pinocchio.Model
        Serial chain of revolute, continuous and prismatic joints (:func:`.joints.joint_axes`).
        The wrapper keeps its own copy, so later changes to ``model`` do not affect the robot.
    name : str
        Human-readable name, used in error messages.
    link_frames : tuple of str, optional
        Names of the model frames returned by :meth:`forward_kinematics`, in order. By default
        the ``dof`` joint frames (named like the joints) followed by the frame ``"tool"`` if the
        model has one, otherwise the last frame of the model (for a URDF, the tip link).
    links : sequence of LinkBox, optional
        The boxes enclosing the moving links (:attr:`links`); none by default, which is enough
        without obstacles.
    disabled_pairs : iterable of pairs of str, optional
        Link pairs the self-collision check leaves out (:attr:`disabled_pairs`; an SRDF's
        ``disable_collisions``), by their :attr:`LinkBox.link` names.

    Raises
    ------
    InvalidInput
        If the model has a joint that is not 1-DoF, ``name`` is empty, a frame is unknown, or a
        link box is on no joint of the model or repeats a name.
    """

    def __init__(
        self,
        model: pin.Model,
        name: str,
        link_frames: tuple[str, ...] | None = None,
        links: Sequence[LinkBox] = (),
        disabled_pairs: Iterable[Collection[str]] = (),
    ):
        if not isinstance(model, pin.Model):
            raise InvalidInput(f"model must be a pinocchio.Model, got {type(model).__name__}")
        if not isinstance(name, str) or not name:
            raise InvalidInput(f"name must be a non-empty string, got {name!r}")
        if model.nq == 0:
            raise InvalidInput(
                f"robot {name}: the model has no joints (a trajectory needs at least one moving "
                "joint)"
            )
        self._joints = joint_axes(model, name)
        self._model = pin.Model(model)
        self._name = name
        self._joint_names = tuple(str(n) for n in self._model.names[1:])
        self._link_frames = self._default_frames() if link_frames is None else tuple(link_frames)
        if not self._link_frames:
            raise InvalidInput(f"robot {name}: link_frames must name at least one frame, got ()")
        unknown = [f for f in self._link_frames if not self._model.existFrame(f)]
        if unknown:
            known = [str(f.name) for f in self._model.frames]
            raise InvalidInput(
                f"robot {name}: link_frames {unknown} are not frames of the model; known: {known}"
            )
        self._frame_ids = [self._model.getFrameId(f) for f in self._link_frames]
        # Created after _default_frames, which may add joint frames to the model copy.
        self._data = self._model.createData()
        self._links = self._checked_links(links)
        self._disabled = _pairs(name, disabled_pairs)
        # A continuous joint's angle is unbounded (Pinocchio's limits there bound cos and sin).
        index = [joint.index_q for joint in self._joints]
        continuous = np.array([joint.continuous for joint in self._joints])
        lower = np.where(continuous, -np.inf, self._model.lowerPositionLimit[index])
        upper = np.where(continuous, np.inf, self._model.upperPositionLimit[index])
        if np.any(lower > upper):
            j = int(np.argmax(lower > upper))
            raise InvalidInput(
                f"robot {name}: joint {j} ({self._joint_names[j]!r}) has lower limit "
                f"{lower[j]} rad above its upper limit {upper[j]} rad"
            )
        self._limits = np.column_stack([lower, upper])
        self._limits.setflags(write=False)

    def _default_frames(self) -> tuple[str, ...]:
        joint_frames = []
        for jname in self._joint_names:
            if not self._model.existFrame(jname, pin.FrameType.JOINT):
                self._model.addJointFrame(self._model.getJointId(jname))
            joint_frames.append(jname)
        if self._model.existFrame(TOOL_FRAME):
            tool = TOOL_FRAME
        else:
            tool = str(self._model.frames[self._model.nframes - 1].name)
        return (*joint_frames, tool)

    def _checked_links(self, links: object) -> tuple[LinkBox, ...]:
        if isinstance(links, LinkBox) or not isinstance(links, Sequence):
            raise InvalidInput(
                f"robot {self._name}: links must be a sequence of LinkBox, got "
                f"{type(links).__name__}"
            )
        seen: set[str] = set()
        for i, box in enumerate(links):
            if not isinstance(box, LinkBox) or not 0 <= box.joint < self.dof:
                raise InvalidInput(
                    f"robot {self._name}: links[{i}] must be a LinkBox on a joint in "
                    f"0..{self.dof - 1}, got {box!r}"
                )
            if box.name in seen:
                raise InvalidInput(
                    f"robot {self._name}: links[{i}] repeats the name {box.name!r}; link box "
                    "names must be unique"
                )
            seen.add(box.name)
        return tuple(links)

    def with_links(self, links: Sequence[LinkBox]) -> Robot:
        """A copy of this robot carrying ``links`` instead of its own link boxes."""
        copy = Robot.__new__(Robot)
        copy.__dict__.update(self.__dict__)
        copy._data = self._model.createData()
        copy._links = copy._checked_links(links)
        return copy

    @classmethod
    def from_urdf(
        cls,
        path: str | PathLike[str],
        package_dirs: Sequence[str | PathLike[str]] | None = None,
        name: str | None = None,
        link_frames: tuple[str, ...] | None = None,
        collision: bool = False,
        lock: Mapping[str, float] | None = None,
        srdf: str | PathLike[str] | None = None,
        geometry: str = "boxes",
    ) -> Robot:
        """Build the robot of a URDF file.

        Parameters
        ----------
        path : path-like
            URDF file.
        package_dirs : sequence of path-like, optional
            Directories searched for ``package://`` URIs (collision meshes use them): each
            holds the packages' folders (for ``package://example-robot-data/robots/...``, the
            folder that holds ``example-robot-data``).
        name : str, optional
            Defaults to the robot name declared in the URDF.
        link_frames : tuple of str, optional
            See :class:`Robot`.
        collision : bool
            Also enclose every collision element on a moving link in a box
            (:func:`hybridplan.robot.urdf.urdf_link_boxes`) and carry them as :attr:`links`;
            by default the robot is kinematic only (enough without obstacles).
        lock : mapping of str to float, optional
            Joints fixed at a value (rad, or m for prismatic joints), such as a gripper's
            fingers: they leave the configuration, and their links ride on the joint before
            them. A ``<mimic>`` joint follows the joint it mimics when that one is locked
            (:mod:`.locking`).
        srdf : path-like, optional
            An SRDF whose ``disable_collisions`` pairs the self-collision check leaves out
            (:attr:`disabled_pairs`).
        geometry : {"boxes", "rounded"}
            The link shapes when ``collision`` is true: plain boxes, or boxes with their edges
            and corners rounded off where the meshes leave them empty (see
            :func:`~hybridplan.robot.urdf.urdf_link_boxes`).
        """
        if not isinstance(collision, bool):
            raise InvalidInput(f"collision must be True or False, got {collision!r}")
        error: Exception | None = None
        with native_stderr() as said:
            try:
                model = pin.buildModelFromUrdf(str(path))
            except (RuntimeError, ValueError) as exc:
                error = exc
        if error is not None:
            reason = " ".join(str(error).split())
            raise InvalidInput(
                f"could not load URDF {str(path)!r}: {reason}{quoted(said, 'urdfdom')}"
            ) from None
        where = f"URDF {str(path)!r}"
        model = locked_model(model, {} if lock is None else lock, mimic_joints(path), where)
        label = name if name is not None else (model.name or "robot")
        disabled: frozenset[frozenset[str]] = frozenset()
        if srdf is not None:
            bodies = [str(f.name) for f in model.frames if f.type == pin.FrameType.BODY]
            disabled = disabled_pairs(srdf, bodies)
        try:
            robot = cls(model, label, link_frames, disabled_pairs=disabled)
        except InvalidInput as exc:
            raise InvalidInput(f"{where}: {exc}") from None
        if not collision:
            return robot
        from .urdf import urdf_link_boxes

        dirs = () if package_dirs is None else package_dirs
        return robot.with_links(urdf_link_boxes(robot, path, dirs, geometry=geometry))

    @property
    def model(self) -> pin.Model:
        """The wrapped :class:`pinocchio.Model` (do not modify it)."""
        return self._model

    @property
    def name(self) -> str:
        return self._name

    @property
    def links(self) -> tuple[LinkBox, ...]:
        """The boxes enclosing the moving links, ``()`` for a robot without collision geometry."""
        return self._links

    @property
    def disabled_pairs(self) -> frozenset[frozenset[str]]:
        """Link pairs ``{link1, link2}`` (:attr:`LinkBox.link` names) the self-collision check
        leaves out, besides neighbours along the chain (an SRDF's ``disable_collisions``)."""
        return self._disabled

    @property
    def dof(self) -> int:
        """Number of joints, ``model.nv`` (a continuous joint counts once)."""
        return int(self._model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in configuration order, ``'universe'`` excluded."""
        return self._joint_names

    @property
    def link_frames(self) -> tuple[str, ...]:
        """Frames returned by :meth:`forward_kinematics`, in order."""
        return self._link_frames

    @property
    def prismatic(self) -> np.ndarray:
        """``(dof,)`` bools: which joints are prismatic (their positions are metres, not
        radians)."""
        return np.array([joint.kind == "P" for joint in self._joints])

    @property
    def joints(self) -> tuple[JointAxis, ...]:
        """Each joint's kind and axis in its own frame (:class:`.joints.JointAxis`)."""
        return self._joints

    @property
    def position_limits(self) -> np.ndarray:
        """``(dof, 2)`` read-only array of ``[lower, upper]`` joint limits in radians."""
        return self._limits

    def _as_configurations(self, name: str, value: object, batch: bool) -> np.ndarray:
        arr = np.asarray(value, dtype=float) if not isinstance(value, np.ndarray) else value
        ok = arr.ndim == (2 if batch else 1) and arr.shape[-1] == self.dof
        if not ok:
            expected = f"(m, {self.dof})" if batch else f"({self.dof},)"
            raise InvalidInput(
                f"{name} has shape {arr.shape} but the robot {self._name} has {self.dof} joints "
                f"(expected shape {expected})"
            )
        return as_float_array(name, arr)

    def check_configuration(self, name: str, q: object) -> np.ndarray:
        """Validate one configuration and return it as a read-only float array.

        Parameters
        ----------
        name : str
            Argument name used in messages.
        q : array_like, shape (dof,)
            Joint positions in radians; limits are inclusive.

        Raises
        ------
        InvalidInput
            If ``q`` has the wrong shape, is not finite, or leaves the position limits.
        """
        q = self._as_configurations(name, q, batch=False)
        lower, upper = self._limits[:, 0], self._limits[:, 1]
        outside = (q < lower) | (q > upper)
        if np.any(outside):
            j = int(np.argmax(outside))
            lo, hi = float(lower[j]), float(upper[j])
            raise InvalidInput(
                f"{name}[{j}] (joint {self._joint_names[j]!r}) = {math.degrees(q[j]):.6g} deg "
                f"({q[j]:.6g} rad) is outside the position limits of robot {self._name}: "
                f"[{math.degrees(lo):.6g}, {math.degrees(hi):.6g}] deg "
                f"([{lo:.6g}, {hi:.6g}] rad)"
            )
        return q

    def forward_kinematics(self, q: object) -> np.ndarray:
        """Poses of :attr:`link_frames` in the world (robot base) frame.

        Limits are not checked here: planners evaluate candidates that may overshoot them, and
        :meth:`check_configuration` is the place for that.

        Parameters
        ----------
        q : array_like, shape (dof,)
            Joint positions in radians.

        Returns
        -------
        numpy.ndarray, shape (n_frames, 4, 4)
            Homogeneous transforms, translations in metres; ``n_frames = dof + 1`` by default
            (joint frames 1..dof, then the tool frame).
        """
        q = self._as_configurations("q", q, batch=False)
        return self._fk(q)

    def forward_kinematics_batch(self, Q: object) -> np.ndarray:
        """:meth:`forward_kinematics` for many configurations.

        Parameters
        ----------
        Q : array_like, shape (m, dof)
            Joint positions in radians, one configuration per row.

        Returns
        -------
        numpy.ndarray, shape (m, n_frames, 4, 4)
        """
        Q = self._as_configurations("Q", Q, batch=True)
        out = np.empty((Q.shape[0], len(self._frame_ids), 4, 4))
        for k, q in enumerate(Q):
            out[k] = self._fk(q)
        return out

    def pinocchio_configuration(self, q: object) -> np.ndarray:
        """Pinocchio's configuration vector ``(model.nq,)`` of ``q`` ``(dof,)`` (a continuous
        joint's angle as its cosine and sine)."""
        q = self._as_configurations("q", q, batch=False)
        return to_pinocchio(self._joints, self._model.nq, q)

    def _fk(self, q: np.ndarray) -> np.ndarray:
        q = to_pinocchio(self._joints, self._model.nq, q)
        pin.framesForwardKinematics(self._model, self._data, q)
        return np.stack([self._data.oMf[f].homogeneous for f in self._frame_ids])

    def point_jacobian(self, q: object, joint: int, point: object) -> np.ndarray:
        """Jacobian ``(3, dof)`` of a point fixed to joint ``joint``'s frame (0-based), at ``q``.

        ``point`` ``(3,)`` is the point's world position (m) at ``q``; the result maps joint
        velocities to its world-frame velocity. Pinocchio's joint Jacobian in the
        ``LOCAL_WORLD_ALIGNED`` frame gives the velocity ``v`` of the joint origin ``o`` and the
        angular velocity ``w``; the point moves with ``v + w x (point - o)``.
        """
        q = self._as_configurations("q", q, batch=False)
        if not 0 <= joint < self.dof:
            raise InvalidInput(f"joint must be in 0..{self.dof - 1}, got {joint}")
        p = as_float_array("point", point, (3,))
        jid = joint + 1
        pin.computeJointJacobians(
            self._model, self._data, to_pinocchio(self._joints, self._model.nq, q)
        )
        J = pin.getJointJacobian(
            self._model, self._data, jid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        r = p - self._data.oMi[jid].translation
        # w x r = -r x w = -[r]_x w
        skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        return J[:3] - skew @ J[3:]

    def __repr__(self) -> str:
        return f"Robot(name={self._name!r}, dof={self.dof})"


def _pairs(robot: str, pairs: Iterable[object]) -> frozenset[frozenset[str]]:
    """``pairs`` (link name pairs) as a set of two-name sets, or :class:`InvalidInput`."""
    out = set()
    for pair in pairs:
        items = tuple(pair) if isinstance(pair, tuple | list | frozenset | set) else ()
        if len(items) != 2 or not all(isinstance(n, str) and n for n in items):
            raise InvalidInput(
                f"robot {robot}: disabled_pairs holds pairs of two link names, got {pair!r}"
            )
        out.add(frozenset(items))
    return frozenset(out)
