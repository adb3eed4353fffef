"""Link-obstacle distances as a CasADi function of joint positions, with an exact Jacobian.

The refinement constrains the signed distance of chosen link-obstacle pairs at chosen
configurations. Coal gives the distance, the witness point ``p`` on the link and the unit normal
``n`` from the link toward the obstacle; moving the link point with velocity ``v`` changes the
distance at the rate ``-n . v`` (for a penetration too: coal's normal keeps that direction), and
Pinocchio's joint Jacobian gives ``v = J_p(q) q'``. So ``dd/dq = -n^T J_p(q)``: exact, no finite
differences. CasADi cannot trace coal, hence a ``casadi.Callback`` that supplies its own Jacobian.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from .checker import CollisionChecker
from .kinematics import frames_and_joints


def pair_distance_gradient(
    checker: CollisionChecker, q: np.ndarray, link: int, part: int
) -> tuple[float, np.ndarray]:
    """Signed distance (m) of one link-obstacle pair at ``q (dof,)`` and its gradient ``(dof,)``
    with respect to ``q`` (m/rad)."""
    found = checker.pair(q, link, part)
    jac = checker.robot.point_jacobian(q, checker.links[link].joint, found.point_link)
    return found.distance, -found.normal @ jac


def pair_distance_gradients(
    checker: CollisionChecker, Q: np.ndarray, pairs: Sequence[tuple[int, int]]
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pair_distance_gradient` of ``pairs[k]`` at ``Q[k]`` for every ``k``: distances
    ``(K,)`` m and gradients ``(K, dof)`` m/rad.

    The link frames and the joint axes of all ``K`` configurations come from batch kinematics
    (:mod:`.kinematics`): the witness point ``p`` moves at ``w_j x (p - o_j)`` per unit of a
    revolute joint ``j`` carrying it (along the axis ``w_j`` for a prismatic one), which gives
    the Jacobian's columns without one Pinocchio call per pair (those cost more than the GJK
    solves, measured: 61 us a call)."""
    Q = checker._batch_input(Q, pairs)
    gradients = np.zeros((len(pairs), checker.robot.dof))
    if not pairs:
        return np.zeros(0), gradients
    frames, (rots, origins) = frames_and_joints(checker.robot, checker.links, Q)
    distance, point, normal = checker.pair_batch(Q, pairs, frames)
    carrier = np.array([checker.links[link].joint for link, _ in pairs])
    kinds = checker.robot.joints
    joints = np.arange(len(kinds))
    # (K, dof, 3): every joint's axis in the world (a column of its rotation for x, y or z).
    axes = np.stack([joint.axis for joint in kinds])
    w = np.einsum("kjab,jb->kja", rots, axes)
    arm = point[:, None, :] - origins  # (K, dof, 3)
    # w x arm for all joints at once (np.cross costs more in its axis shuffling than the sum).
    rate = np.stack(
        [
            w[..., 1] * arm[..., 2] - w[..., 2] * arm[..., 1],
            w[..., 2] * arm[..., 0] - w[..., 0] * arm[..., 2],
            w[..., 0] * arm[..., 1] - w[..., 1] * arm[..., 0],
        ],
        axis=-1,
    )
    prismatic = np.array([joint.kind == "P" for joint in kinds])
    rate[:, prismatic] = w[:, prismatic]
    along = -np.einsum("ki,kji->kj", normal, rate)
    gradients[:] = np.where(carrier[:, None] >= joints[None, :], along, 0.0)
    return distance, gradients


class _Cache:
    """Distances and gradients at the last configurations asked for: Ipopt asks for the values
    and then the Jacobian at the same point, and each costs a GJK call per pair."""

    def __init__(self, checker: CollisionChecker, pairs: Sequence[tuple[int, int]]) -> None:
        self.checker = checker
        self.pairs = list(pairs)
        self.key: bytes | None = None
        self.values = np.zeros(len(self.pairs))
        self.gradients = np.zeros((len(self.pairs), checker.robot.dof))

    def at(self, stacked: ca.DM) -> tuple[np.ndarray, np.ndarray]:
        Q = np.asarray(stacked, dtype=float).reshape(len(self.pairs), self.checker.robot.dof)
        key = Q.tobytes()
        if key != self.key:
            # Ipopt probes a failed step with non-finite values: report it as such (it then
            # shortens the step).
            self.values[:], self.gradients[:] = np.nan, 0.0
            finite = np.flatnonzero(np.all(np.isfinite(Q), axis=1))
            pairs = [self.pairs[k] for k in finite]
            values, gradients = pair_distance_gradients(self.checker, Q[finite], pairs)
            # Touching shapes can leave GJK without a normal: no descent direction there.
            gradients[~np.all(np.isfinite(gradients), axis=1)] = 0.0
            self.values[finite], self.gradients[finite] = values, gradients
            self.key = key
        return self.values, self.gradients


class DistanceCallback(ca.Callback):
    """``d = f(Q)``: signed distances ``(K, 1)`` of ``K`` link-obstacle pairs.

    Input: the ``K`` configurations stacked into one column ``(dof * K, 1)``; configuration
    ``k`` (rad) is paired with ``pairs[k] = (link index, obstacle part index)`` of ``checker``.
    The Jacobian ``(K, dof * K)`` is block diagonal. Keep the object alive while a function
    built on it is in use (CasADi holds no reference to Python callbacks).
    """

    def __init__(
        self, checker: CollisionChecker, pairs: Sequence[tuple[int, int]], name: str = "distance"
    ) -> None:
        ca.Callback.__init__(self)
        self._cache = _Cache(checker, pairs)
        self._k = len(self._cache.pairs)
        self._dof = checker.robot.dof
        self._jacobian: _DistanceJacobian | None = None
        self.construct(name, {})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self._dof * self._k, 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self._k, 1)

    def eval(self, arg: Sequence[ca.DM]) -> list[ca.DM]:
        values, _ = self._cache.at(arg[0])
        return [ca.DM(values)]

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(
        self, name: str, inames: Sequence[str], onames: Sequence[str], opts: Mapping[str, Any]
    ) -> ca.Function:
        self._jacobian = _DistanceJacobian(name, self._cache, self._dof, opts)
        return self._jacobian


class _DistanceJacobian(ca.Callback):
    """The block-diagonal Jacobian of :class:`DistanceCallback`."""

    def __init__(self, name: str, cache: _Cache, dof: int, opts: Mapping[str, Any]) -> None:
        ca.Callback.__init__(self)
        self._cache = cache
        self._k = len(cache.pairs)
        self._dof = dof
        rows = np.repeat(np.arange(self._k), dof).tolist()
        cols = np.arange(self._k * dof).tolist()
        self._pattern = ca.Sparsity.triplet(self._k, self._k * dof, rows, cols)
        self.construct(name, opts)

    def get_n_in(self) -> int:
        return 2  # the nominal input and the nominal output

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        if i == 0:
            return ca.Sparsity.dense(self._dof * self._k, 1)
        return ca.Sparsity(self._k, 1)  # the nominal output is not needed

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self._pattern

    def eval(self, arg: Sequence[ca.DM]) -> list[ca.DM]:
        _, gradients = self._cache.at(arg[0])
        # Column c = k * dof + j holds one entry, row k: the nonzeros in column order are the
        # gradients row after row.
        return [ca.DM(self._pattern, gradients.ravel())]
