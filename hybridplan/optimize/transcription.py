"""The jerk-limited minimum time through via-points, by direct transcription: a yardstick.

Every smooth trajectory family (the paper's quintic B-spline, or any richer one) is a
jerk-limited motion, so the fastest jerk-limited motion through the same via-points, in order,
with the same limits, bounds how fast a family can get. This module computes it the way optimal
control does: per joint a triple integrator (position, velocity, acceleration) driven by a
piecewise-constant jerk, ``steps`` equal steps per segment between consecutive via-points,
integrated exactly from step to step, the segment durations free, the total time minimised by
Ipopt through CasADi.

What it is and is not:

- Jerk and acceleration limits hold exactly (jerk is constant on a step, acceleration linear).
  Velocity and position are bounded at the nodes; within a step they can exceed the node values
  by at most ``J dt^2 / 8`` and ``A dt^2 / 8`` plus higher terms (about 1e-5 rad/s at 300 steps on
  the paper benchmark), which is why it is a reference and not a trajectory we return.
- The end jerk is left free: a zero jerk at an instant constrains no piecewise-constant motion,
  and leaving it out keeps the value a bound for families that do impose it.
- Equal steps per segment quantise the switching instants; the value converges from above as
  ``steps`` grows (measured in ``benchmarks/bench_shape.py``).

No library computes this (Drake and others solve the B-spline relaxation, not the exact
triple integrator), so the transcription is written here; CasADi supplies the exact derivatives
and the sparse Ipopt solve.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._validation import as_float_array, check_number
from ..config import BoundaryConditions, Limits
from ..errors import InvalidInput
from ..trajectory.limits import limit_check
from ..trajectory.spline import ViaPointSpline
from .refine.records import SolveOutcome


@dataclass(frozen=True)
class JerkLimitedMotion:
    """The result of :func:`jerk_limited_min_time`.

    ``times`` ``(K + 1,)`` s are the nodes (``K = steps * (n - 1)``); ``position``,
    ``velocity``, ``acceleration`` ``(K + 1, dof)`` the states there and ``jerk`` ``(K, dof)`` the
    constant jerk of each step. ``segments`` ``(n - 1,)`` are the durations between
    consecutive via-points. ``outcome`` says how Ipopt ended (``CONVERGED`` or
    ``SOLVER_FAILED``); ``iterations`` and ``seconds`` (wall time of the solve) describe it.
    """

    duration: float
    segments: np.ndarray
    times: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    outcome: SolveOutcome
    iterations: int
    seconds: float


def _start(
    via: np.ndarray, limits: Limits, boundary: BoundaryConditions, steps: int
) -> tuple[np.ndarray, np.ndarray]:
    """A feasible start: the paper family's spline with equal intervals, time-scaled to just meet
    the limits (exactly, :func:`limit_check`), sampled at the nodes. Returns the segment
    durations and the states ``(3, K + 1, dof)``."""
    n, dof = via.shape
    spline = ViaPointSpline(via, np.ones(n + 1), boundary=boundary)
    lower, upper = _bands(limits, dof)
    check = limit_check(spline.coeffs[None], spline.intervals[None], lower, upper)
    scale = float(check.time_scale[0])
    if not np.isfinite(scale):
        raise InvalidInput(
            "the start trajectory leaves the position limits between via-points; the "
            "transcription needs a start inside them (closer via-points or wider limits)"
        )
    spline = ViaPointSpline(via, np.ones(n + 1) * scale * 1.001, boundary=boundary)
    segments = np.diff(spline.via_times)
    times = _node_times(spline.via_times, steps)
    states = np.stack([spline(np.clip(times, 0.0, spline.duration), nu) for nu in range(3)])
    return segments, states


def _node_times(via_times: np.ndarray, steps: int) -> np.ndarray:
    fractions = np.arange(steps) / steps
    inner = (via_times[:-1, None] + np.diff(via_times)[:, None] * fractions).ravel()
    return np.append(inner, via_times[-1])


def _bands(limits: Limits, dof: int) -> tuple[np.ndarray, np.ndarray]:
    """``(4, dof)`` lower and upper bands: position, velocity, acceleration, jerk."""
    if limits.position is None:
        pos = np.tile([[-np.inf], [np.inf]], (1, dof))
    else:
        pos = limits.position.T
    rates = np.stack([limits.velocity, limits.acceleration, limits.jerk])
    return np.vstack([pos[:1], -rates]), np.vstack([pos[1:], rates])


def jerk_limited_min_time(
    via: object,
    limits: Limits,
    *,
    steps: int = 300,
    boundary: BoundaryConditions | None = None,
    max_iter: int = 3000,
) -> JerkLimitedMotion:
    """The minimum time of a jerk-limited motion through ``via`` (in order) within ``limits``.

    Parameters
    ----------
    via : (n, dof) array_like
        Via-points (rad), ``n >= 2``; every one is met exactly at a node.
    limits : Limits
        Velocity, acceleration and jerk limits and, when set, position bounds (at the nodes).
    steps : int
        Equal steps per segment (between consecutive via-points).
    boundary : BoundaryConditions, optional
        Start and end velocity and acceleration (zero by default); the end jerks are free.
    max_iter : int
        Ipopt's iteration limit.
    """
    via_arr = as_float_array("via", via, (None, limits.dof))
    n, dof = via_arr.shape
    if n < 2:
        raise InvalidInput(f"via needs at least 2 via-points (rows), got {n}")
    steps = int(check_number("steps", steps, 1.0))
    boundary = boundary if boundary is not None else BoundaryConditions()
    ends = boundary.as_array(dof)  # (2, 3, dof)
    segments0, states0 = _start(via_arr, limits, boundary, steps)
    k_steps = steps * (n - 1)

    h = ca.SX.sym("h", n - 1)
    q = ca.SX.sym("q", dof, k_steps + 1)
    v = ca.SX.sym("v", dof, k_steps + 1)
    a = ca.SX.sym("a", dof, k_steps + 1)
    j = ca.SX.sym("j", dof, k_steps)
    dt = ca.repmat(ca.kron(h.T, ca.DM.ones(1, steps)) / steps, dof, 1)  # (dof, K)
    q0, v0, a0 = q[:, :-1], v[:, :-1], a[:, :-1]
    # Exact integration of a constant jerk over one step.
    dynamics = ca.vertcat(
        ca.vec(q[:, 1:] - (q0 + dt * (v0 + dt * (a0 / 2 + dt * j / 6)))),
        ca.vec(v[:, 1:] - (v0 + dt * (a0 + dt * j / 2))),
        ca.vec(a[:, 1:] - (a0 + dt * j)),
    )
    x = ca.vertcat(h, ca.vec(q), ca.vec(v), ca.vec(a), ca.vec(j))

    lower, upper = _bands(limits, dof)
    node_lo = [np.tile(lower[r][:, None], (1, k_steps + 1)) for r in range(3)]
    node_hi = [np.tile(upper[r][:, None], (1, k_steps + 1)) for r in range(3)]
    for i in range(n):
        node_lo[0][:, i * steps] = node_hi[0][:, i * steps] = via_arr[i]
    for side, node in ((0, 0), (1, k_steps)):
        for r in (1, 2):
            node_lo[r][:, node] = node_hi[r][:, node] = ends[side, r - 1]
    jerk_lo = np.tile(lower[3][:, None], (1, k_steps))
    jerk_hi = np.tile(upper[3][:, None], (1, k_steps))
    # Column-major like ca.vec.
    lbx = np.concatenate(
        [np.full(n - 1, 1e-3)] + [b.ravel(order="F") for b in (*node_lo, jerk_lo)]
    )
    ubx = np.concatenate(
        [np.full(n - 1, np.inf)] + [b.ravel(order="F") for b in (*node_hi, jerk_hi)]
    )
    dt0 = np.repeat(segments0 / steps, steps)
    jerk0 = np.diff(states0[2], axis=0) / dt0[:, None]
    x0 = np.concatenate(
        [segments0]
        + [s.T.ravel(order="F") for s in states0]
        + [np.clip(jerk0.T, jerk_lo, jerk_hi).ravel(order="F")]
    )
    options = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-9,
        "ipopt.max_iter": max_iter,
    }
    solver = ca.nlpsol("transcription", "ipopt", {"x": x, "f": ca.sum1(h), "g": dynamics}, options)
    start = time.perf_counter()
    solution = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
    seconds = time.perf_counter() - start
    stats = solver.stats()
    xs = np.asarray(solution["x"]).ravel()
    offsets = np.cumsum([n - 1] + [dof * (k_steps + 1)] * 3 + [dof * k_steps])
    parts = np.split(xs, offsets[:-1])
    segments = parts[0]
    pos, vel, acc = (p.reshape(k_steps + 1, dof) for p in parts[1:4])
    jerk = parts[4].reshape(k_steps, dof)
    via_times = np.concatenate([[0.0], np.cumsum(segments)])
    return JerkLimitedMotion(
        duration=float(segments.sum()),
        segments=segments,
        times=_node_times(via_times, steps),
        position=pos,
        velocity=vel,
        acceleration=acc,
        jerk=jerk,
        outcome=SolveOutcome.CONVERGED if stats["success"] else SolveOutcome.SOLVER_FAILED,
        iterations=int(stats["iter_count"]),
        seconds=seconds,
    )
