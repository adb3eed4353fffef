"""Export a trajectory or a whole plan to plain formats: ROS-style messages, CSV tables, JSON.

Everything here stays at the edge of the package: it reads a :class:`ViaPointSpline` or a
:class:`PlanResult` and returns built-in Python types (or writes files), nothing imports it back.
Units are SI with radians, except where ``units="deg"`` asks for degrees explicitly.

- :func:`joint_trajectory` / :func:`write_joint_trajectory`: the layout of ROS
  ``trajectory_msgs/JointTrajectory`` as a dict (ROS 2 durations, or ROS 1's) or a JSON file.
- :func:`samples_table` / :func:`write_csv`: time, position, velocity, acceleration and jerk on a
  uniform grid.
- :func:`result_dict` / :func:`write_result_json`: the front, the selection, the metrics, the
  refinement records and the library versions, as strict JSON (no ``NaN``/``Infinity``).
"""

from __future__ import annotations

import csv
import dataclasses
import enum
import importlib
import importlib.metadata
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._validation import check_int
from ..collision.shapes import Obstacle, Union
from ..config import BoundaryConditions
from ..errors import InvalidInput
from ..inputs import PlanInputs
from ..optimize.diagnosis import Diagnosis
from ..optimize.shape.front import ShapeFront
from ..result import PlanResult
from ..robot.joints import JointAxis
from ..trajectory.spline import ViaPointSpline, sample_count
from ..trajectory.steps import JerkStepTrajectory, Trajectory

__all__ = [
    "MAX_CSV_ROWS",
    "inputs_dict",
    "joint_trajectory",
    "result_dict",
    "samples_table",
    "trajectory_dict",
    "trajectory_from_dict",
    "versions",
    "write_joint_trajectory",
    "write_csv",
    "write_result_json",
]

_NS_PER_S = 1_000_000_000
# samples_table's default bound: a million rows of a six-joint arm are about 250 MB of CSV.
MAX_CSV_ROWS = 1_000_000
_UNITS = ("rad", "deg")
_PREFIXES = ("q", "qd", "qdd", "qddd")  # derivative orders 0..3 in the table's column names
_UNIT_NAMES = {
    "rad": ("rad", "rad/s", "rad/s^2", "rad/s^3"),
    "deg": ("deg", "deg/s", "deg/s^2", "deg/s^3"),
}
# (key in the output, distribution names to ask importlib.metadata, module to fall back on)
_PACKAGES = (
    ("hybridplan", ("hybridplan",), "hybridplan"),
    ("numpy", ("numpy",), "numpy"),
    ("scipy", ("scipy",), "scipy"),
    ("casadi", ("casadi",), "casadi"),
    ("pinocchio", ("pin", "pinocchio"), "pinocchio"),  # PyPI's wheel is named "pin"
    ("coal", ("coal",), "coal"),
)


def _names(joint_names: Sequence[str] | None, dof: int) -> list[str]:
    """``joint_names`` as a list of ``dof`` unique strings (``joint1..`` when ``None``)."""
    if joint_names is None:
        return [f"joint{j + 1}" for j in range(dof)]
    if isinstance(joint_names, str):
        raise InvalidInput(
            f"joint_names must be a sequence of {dof} strings, got the single string "
            f"{joint_names!r}"
        )
    names = [str(n) for n in joint_names]
    if len(names) != dof:
        raise InvalidInput(
            f"joint_names has {len(names)} names but the trajectory has {dof} joints"
        )
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise InvalidInput(f"joint_names must be unique, got duplicates {duplicates}")
    return names


def _positive(name: str, value: object, unit: str) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidInput(
            f"{name} must be a positive number ({unit}), got {type(value).__name__} {value!r}"
        ) from None
    if not (math.isfinite(x) and x > 0):
        raise InvalidInput(f"{name} must be a positive finite number ({unit}), got {value!r}")
    return x


def joint_trajectory(
    trajectory: Trajectory,
    joint_names: Sequence[str],
    dt: float = 0.01,
    max_points: int = MAX_CSV_ROWS,
    ros1: bool = False,
) -> dict:
    """The trajectory in the layout of ROS ``trajectory_msgs/JointTrajectory``, as plain types.

    Parameters
    ----------
    trajectory : ViaPointSpline or JerkStepTrajectory
    joint_names : sequence of dof str
        For example ``Robot.joint_names``.
    dt : float
        Spacing of the points (s), at least 1 ns.
    max_points : int
        The most points the message may have (:class:`InvalidInput` beyond, before sampling).
    ros1 : bool
        ROS 1's duration fields (``secs``, ``nsecs``) instead of ROS 2's (``sec``,
        ``nanosec``).

    Returns
    -------
    dict
        ``{"joint_names": [...], "points": [{"positions", "velocities", "accelerations",
        "effort": [], "time_from_start": {"sec", "nanosec"}}, ...]}`` in SI units and radians.
        Points sit every ``dt`` from 0 and one always at the end. Times are whole nanoseconds
        (the message's resolution); each point's values are evaluated at exactly the time it
        carries, so the message is self-consistent. The last point is stamped at the duration
        rounded down to the nanosecond (at most 1 ns early, where every derivative the boundary
        conditions fix is still at its end value to within rounding). The header is left out:
        stamping it is the publisher's job.
    """
    if not isinstance(ros1, bool):
        raise InvalidInput(f"ros1 must be True or False, got {ros1!r}")
    seconds, nanoseconds = ("secs", "nsecs") if ros1 else ("sec", "nanosec")
    dt = _positive("dt", dt, "s")
    if dt < 1.0 / _NS_PER_S:
        raise InvalidInput(f"dt must be at least 1e-9 s (time_from_start resolution), got {dt}")
    names = _names(joint_names, trajectory.dof)
    max_points = check_int("max_points", max_points, 1)
    needed = sample_count(trajectory.duration, dt)
    if needed > max_points:
        raise InvalidInput(
            f"a point every {dt:g} s over {trajectory.duration:.6g} s gives {needed:,} points, "
            f"more than max_points = {max_points:,}"
        )
    end_ns = math.floor(trajectory.duration * _NS_PER_S)
    grid_ns = np.rint(np.arange(math.floor(end_ns / (dt * _NS_PER_S)) + 1) * dt * _NS_PER_S)
    stamps = [int(ns) for ns in grid_ns if ns < end_ns] + [end_ns]
    t = np.minimum(np.array(stamps, dtype=float) / _NS_PER_S, trajectory.duration)
    q, qd, qdd = (trajectory(t, nu) for nu in range(3))
    points = [
        {
            "positions": q[k].tolist(),
            "velocities": qd[k].tolist(),
            "accelerations": qdd[k].tolist(),
            "effort": [],
            "time_from_start": {seconds: ns // _NS_PER_S, nanoseconds: ns % _NS_PER_S},
        }
        for k, ns in enumerate(stamps)
    ]
    return {"joint_names": names, "points": points}


def samples_table(
    trajectory: Trajectory,
    rate_hz: float = 1000.0,
    units: str = "rad",
    joint_names: Sequence[str] | None = None,
    max_rows: int = MAX_CSV_ROWS,
) -> tuple[list[str], np.ndarray]:
    """Time and the first four derivatives on a uniform grid, one row per sample.

    Parameters
    ----------
    trajectory : ViaPointSpline
    rate_hz : float
        Samples per second; spacing ``1 / rate_hz`` from ``t = 0``, the end time always included
        (see :meth:`ViaPointSpline.sample`).
    units : {"rad", "deg"}
        Angles of all four derivative orders in radians or degrees; time stays in seconds.
    joint_names : sequence of dof str, optional
        Column suffixes; ``joint1 .. joint<dof>`` by default.
    max_rows : int
        The most rows the table may have (:class:`InvalidInput` beyond, before sampling).

    Returns
    -------
    header : list of str
        ``["t", "q_<name>"..., "qd_<name>"..., "qdd_<name>"..., "qddd_<name>"...]``.
    rows : (k, 1 + 4 * dof) ndarray
    """
    rate_hz = _positive("rate_hz", rate_hz, "Hz")
    if units not in _UNITS:
        raise InvalidInput(f"units must be one of {_UNITS}, got {units!r}")
    names = _names(joint_names, trajectory.dof)
    max_rows = check_int("max_rows", max_rows, 1)
    rows = sample_count(trajectory.duration, 1.0 / rate_hz)
    if rows > max_rows:
        raise InvalidInput(
            f"{rate_hz:g} Hz over {trajectory.duration:.6g} s gives {rows:,} rows, more than "
            f"max_rows = {max_rows:,}"
        )
    samples = trajectory.sample(1.0 / rate_hz, max_samples=rows)
    blocks = [samples.position, samples.velocity, samples.acceleration, samples.jerk]
    if units == "deg":
        blocks = [np.rad2deg(b) for b in blocks]
    header = ["t"] + [f"{p}_{n}" for p in _PREFIXES for n in names]
    return header, np.column_stack([samples.t, *blocks])


def write_csv(
    path: str | os.PathLike[str],
    trajectory: Trajectory,
    rate_hz: float = 1000.0,
    units: str = "rad",
    joint_names: Sequence[str] | None = None,
    max_rows: int = MAX_CSV_ROWS,
) -> Path:
    """Write :func:`samples_table` as CSV and return the path.

    The header line notes every column's unit (``t [s]``, ``q_joint1 [deg]``,
    ``qd_joint1 [deg/s]``, ...); values are written with ``repr`` so they read back bit for bit.
    """
    header, rows = samples_table(trajectory, rate_hz, units, joint_names, max_rows)
    dof = trajectory.dof
    unit_of = ["s"] + [u for u in _UNIT_NAMES[units] for _ in range(dof)]
    path = Path(path)
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([f"{h} [{u}]" for h, u in zip(header, unit_of)])
        writer.writerows([repr(v) for v in row] for row in rows.tolist())
    return path


def _jsonable(value: Any, lenient: bool = False) -> Any:
    """``value`` with arrays, tuples, numpy scalars and dataclasses turned into JSON types.

    Non-finite floats become ``None`` (strict JSON has no ``NaN``/``Infinity``). A type with no
    JSON form raises ``TypeError`` rather than being stringified silently, unless ``lenient``
    (used for the configuration only, a record whose fields may grow) makes it its ``repr``.
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.bool_):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, enum.Enum):
        return _jsonable(value.value, lenient)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return x if math.isfinite(x) else None
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist(), lenient)
    if isinstance(value, dict):
        return {str(k): _jsonable(v, lenient) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v, lenient) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = dataclasses.fields(value)
        return {f.name: _jsonable(getattr(value, f.name), lenient) for f in fields}
    if lenient:
        return repr(value)
    raise TypeError(f"no JSON form for {type(value).__name__}: {value!r}")


def _front_dict(front: Any) -> dict:
    return {
        "intervals": _jsonable(front.intervals),
        "objectives": _jsonable(front.objectives),
        "violation": _jsonable(front.violation),
        "membership": _jsonable(front.membership),
        "clearance": _jsonable(front.clearance),
    }


def _version(distributions: Sequence[str], module: str) -> str | None:
    for dist in distributions:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            pass
    try:
        return str(importlib.import_module(module).__version__)
    except (ImportError, AttributeError):
        return None


def versions() -> dict[str, str | None]:
    """Installed versions of hybridplan and the libraries it relies on (``None`` if absent)."""
    return {key: _version(dists, module) for key, dists, module in _PACKAGES}


def _obstacle_dict(obstacle: Obstacle) -> dict:
    """One obstacle as ``{"shape": "sphere", ...its fields}`` (a union lists its ``parts``)."""
    fields = {f.name: getattr(obstacle, f.name) for f in dataclasses.fields(obstacle)}
    if isinstance(obstacle, Union):
        fields["parts"] = [_obstacle_dict(part) for part in obstacle.parts]
    return {"shape": type(obstacle).__name__.lower(), **_jsonable(fields)}


def inputs_dict(inputs: PlanInputs) -> dict:
    """What a plan was made from (:class:`PlanInputs`) as JSON-ready built-in types, SI units.

    Keys: ``units``, ``robot`` (its name), ``joint_names``, ``joint_kinds`` (``"revolute"``,
    ``"continuous"`` or ``"prismatic"`` per joint), ``via`` (n, dof), ``limits``
    (``velocity``, ``acceleration``, ``jerk`` (dof,), ``position`` (dof, 2) as used, and
    ``position_from_robot``), ``boundary`` (``start``/``end`` velocity, acceleration and jerk
    per joint), ``obstacles`` (``shape`` and the shape's fields, metres, world frame) and
    ``links`` (the robot's link boxes: ``name``, ``joint``, ``half_extents``, ``placement``,
    ``link``, ``radius``).
    """
    limits = inputs.limits
    ends = inputs.boundary.as_array(inputs.robot.dof)
    orders = ("velocity", "acceleration", "jerk")
    return {
        "units": {"angle": "rad", "length": "m", "time": "s"},
        "robot": inputs.robot_name,
        "joint_names": list(inputs.joint_names),
        "joint_kinds": [_joint_kind(joint) for joint in inputs.robot.joints],
        "via": _jsonable(inputs.via),
        "limits": {
            "velocity": _jsonable(limits.velocity),
            "acceleration": _jsonable(limits.acceleration),
            "jerk": _jsonable(limits.jerk),
            "position": _jsonable(limits.position),
            "position_from_robot": bool(inputs.position_from_robot),
        },
        "boundary": {
            f"{side}_{order}": _jsonable(ends[s, k])
            for s, side in enumerate(("start", "end"))
            for k, order in enumerate(orders)
        },
        "obstacles": [_obstacle_dict(o) for o in inputs.obstacles],
        "links": [_jsonable(box) for box in inputs.links],
    }


def _joint_kind(joint: JointAxis) -> str:
    if joint.kind == "P":
        return "prismatic"
    return "continuous" if joint.continuous else "revolute"


def trajectory_dict(trajectory: Trajectory) -> dict:
    """One trajectory of either family as JSON-ready types, with ``family`` (``"paper"`` or
    ``"jerk-step"``), ``via`` (n, dof) rad (where the via-points are passed), ``via_times``,
    ``duration`` and ``jerk_rms`` per joint, and what rebuilds it
    (:func:`trajectory_from_dict`): for the paper family ``mode``, ``intervals`` (the decision
    vector) and ``times`` (with the virtual points); for the jerk-step family the node
    ``times``, the ``position``, ``velocity``, ``acceleration`` at every node (K + 1, dof), the
    ``jerk`` of every step (K, dof) and the ``via_index`` of every via-point's node."""
    common = {
        "via": _jsonable(trajectory.via),
        "via_times": _jsonable(trajectory.via_times),
        "duration": float(trajectory.duration),
        "jerk_rms": _jsonable(trajectory.jerk_rms),
    }
    if isinstance(trajectory, JerkStepTrajectory):
        return {
            "family": "jerk-step",
            **common,
            "times": _jsonable(trajectory.times),
            "position": _jsonable(trajectory.position),
            "velocity": _jsonable(trajectory.velocity),
            "acceleration": _jsonable(trajectory.acceleration),
            "jerk": _jsonable(trajectory.jerk),
            "via_index": _jsonable(trajectory.via_index),
        }
    return {
        "family": "paper",
        **common,
        "mode": trajectory.mode,
        "intervals": _jsonable(trajectory.decision),
        "times": _jsonable(trajectory.times),
    }


def trajectory_from_dict(data: dict, boundary: BoundaryConditions | None = None) -> Trajectory:
    """The trajectory :func:`trajectory_dict` wrote (``result.json``'s ``trajectory`` and every
    member of ``shape.members``), rebuilt to be sampled again. A paper-family member with end
    conditions other than zero needs its ``boundary`` (``result.json``'s ``inputs``)."""
    family = data.get("family", "paper")
    if family == "jerk-step":
        arrays = {
            key: np.asarray(data[key], dtype=float)
            for key in ("times", "position", "velocity", "acceleration", "jerk")
        }
        return JerkStepTrajectory(**arrays, via_index=np.asarray(data["via_index"], dtype=int))
    if family != "paper":
        raise InvalidInput(f"trajectory family must be 'paper' or 'jerk-step', got {family!r}")
    return ViaPointSpline(data["via"], data["intervals"], data["mode"], boundary)


def _shape_dict(shape: ShapeFront) -> dict:
    """The front of both families: every member in full (:func:`trajectory_dict`)."""
    return {
        "family": [f.value for f in shape.family],
        "objectives": _jsonable(shape.objectives),
        "violation": _jsonable(shape.violation),
        "clearance": _jsonable(shape.clearance),
        "membership": _jsonable(shape.membership),
        "selected": int(shape.selected),
        "hypervolume": float(shape.hypervolume),
        "min_time": _jsonable(shape.min_time),
        "paper_min_time": _jsonable(shape.paper_min_time),
        "steps": _jsonable(shape.steps),
        "seconds": float(shape.seconds),
        "solves": [_jsonable(solve) for solve in shape.solves],
        "members": [trajectory_dict(m) for m in shape.members],
    }


def result_dict(result: PlanResult, joint_names: Sequence[str] | None = None) -> dict:
    """A :class:`PlanResult` as JSON-ready built-in types (strict JSON: no NaN or Infinity).

    Units are SI: objectives ``[S1, S2]`` in s and rad/s^3, intervals in s, clearance in m.
    Non-finite numbers become ``None``: ``clearance`` without obstacles (``inf``), the membership
    of infeasible members (``nan``). Enumerations become their values.

    Keys: ``status`` (``"ok"``, ``"infeasible"`` or ``"colliding"``), ``success``, ``message``,
    ``front`` (``intervals`` (m, n_h), ``objectives`` (m, 2), ``violation``, ``membership``,
    ``clearance``), ``selected``, ``selection`` (``rule``: ``"knee"``, ``"fastest"``, ``"time"``
    or ``"jerk"``; ``bound``: the budget in s or rad/s^3, ``None`` for the first two; ``met``:
    whether a feasible member met it), ``seed``, ``evaluations``, ``clearance`` (the selected
    member's), ``trajectory`` (the selected one: ``joint_names`` and :func:`trajectory_dict`;
    with shape freedom it may be of the jerk-step family), ``metrics`` (every field of
    :class:`Metrics`), ``history``, ``timings`` (s), ``refinements`` (every field of each
    :class:`hybridplan.optimize.refine.Refinement`), ``swarm_front`` (its objectives, or
    ``None`` without refinement), ``swarm_metrics``, ``shape`` (with shape freedom, the front of
    both families with every member in full, ``None`` otherwise), ``diagnosis`` (when nothing
    feasible was found: every field of :class:`hybridplan.Diagnosis`, ``advice`` as the
    :class:`hybridplan.Advice` names and ``advice_text`` as their words; ``None`` otherwise),
    ``inputs`` (:func:`inputs_dict`), ``config`` (the :class:`PlannerConfig`) and ``versions``.
    ``joint_names`` defaults to the robot's.
    """
    trajectory = result.trajectory
    given = result.inputs.joint_names if joint_names is None else joint_names
    names = _names(given, trajectory.dof)
    swarm_front = result.swarm_front
    return {
        "status": result.status.value,
        "success": bool(result.success),
        "message": str(result.message),
        "front": _front_dict(result.front),
        "selected": int(result.selected),
        "selection": {
            "rule": result.config.selection.rule.value,
            "bound": result.config.selection.bound,
            "met": bool(result.selection_met),
        },
        "seed": _jsonable(result.seed),
        "evaluations": int(result.evaluations),
        "clearance": _jsonable(result.clearance),
        "trajectory": {"joint_names": names, **trajectory_dict(trajectory)},
        "metrics": _jsonable(result.metrics),
        "history": _jsonable(result.history),
        "timings": _jsonable(dict(result.timings)),
        "refinements": [_jsonable(r) for r in result.refinements],
        "swarm_front": (
            None if swarm_front is None else {"objectives": _jsonable(swarm_front.objectives)}
        ),
        "swarm_metrics": _jsonable(result.swarm_metrics),
        "shape": None if result.shape is None else _shape_dict(result.shape),
        "diagnosis": None if result.diagnosis is None else _diagnosis_dict(result.diagnosis),
        "inputs": inputs_dict(result.inputs),
        "config": _jsonable(result.config, lenient=True),
        "versions": versions(),
    }


def _diagnosis_dict(diagnosis: Diagnosis) -> dict:
    out = _jsonable(diagnosis)
    out["advice"] = [a.name for a in diagnosis.advice]
    out["advice_text"] = [a.value for a in diagnosis.advice]
    return out


def write_joint_trajectory(
    path: str | os.PathLike[str],
    trajectory: Trajectory,
    joint_names: Sequence[str],
    dt: float = 0.01,
    max_points: int = MAX_CSV_ROWS,
    ros1: bool = False,
) -> Path:
    """Write :func:`joint_trajectory` as strict JSON (indented) and return the path."""
    path = Path(path)
    data = joint_trajectory(trajectory, joint_names, dt, max_points, ros1)
    path.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    return path


def write_result_json(
    path: str | os.PathLike[str], result: PlanResult, joint_names: Sequence[str] | None = None
) -> Path:
    """Write :func:`result_dict` as strict JSON (``allow_nan=False``, indented) and return the
    path."""
    path = Path(path)
    data = result_dict(result, joint_names)
    path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    return path
