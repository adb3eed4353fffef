"""Scenario files: a planning task (robot, via-points, limits, obstacles, settings) in TOML.

A scenario file is the edge where degrees are allowed: ``[scenario] units`` says whether its
joint angles (via-points, position limits, velocity/acceleration/jerk limits) are in ``"deg"``
or ``"rad"``; :func:`load_scenario` converts them to the API's radians. Lengths are metres,
times seconds, and orientations (``rpy``) radians as in URDF. ``docs/scenarios.md`` describes
the layout; ``examples/scenarios/`` holds the paper's benchmark and obstacle scenes.

Every key is checked: an unknown or misspelt key is an error that lists the allowed ones, and
every error is a :class:`ScenarioError` naming the file, the key path and what was expected.
"""

from __future__ import annotations

import math
import stat
import tomllib
from dataclasses import dataclass, fields
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..collision.shapes import Box, Capsule, Cylinder, Sphere
from ..config import Limits, PlannerConfig, RefineConfig, Selection, ShapeConfig, SwarmConfig
from ..robot import ARMS, LinkBox, Robot, example_robot, puma560, urdf_link_boxes
from ..robot.catalogue import arm_files
from ..robot.locking import joint_types
from ..robot.urdf import GEOMETRIES
from .reader import KeyReader, ScenarioError, describe

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_scenario"]

UNITS = ("deg", "rad")
# The most a scenario file may hold: a dense path of 100,000 six-joint via-points fits.
MAX_SCENARIO_BYTES = 16 * 2**20
REFINE_MODES = ("none", "selected", "all")
_SECTIONS = ("scenario", "robot", "via", "limits", "planner", "obstacles", "links")
_REQUIRED_SECTIONS = ("scenario", "robot", "via", "limits")
_SHAPE_KEYS = {
    "sphere": ("shape", "radius", "center"),
    "box": ("shape", "size", "center", "rpy"),
    "cylinder": ("shape", "radius", "length", "center", "rpy"),
    "capsule": ("shape", "radius", "length", "center", "rpy"),
}
_MOVEIT_KEYS = (
    "has_velocity_limits",
    "max_velocity",
    "has_acceleration_limits",
    "max_acceleration",
    "has_jerk_limits",
    "max_jerk",
    "has_position_limits",
    "min_position",
    "max_position",
)


@dataclass(frozen=True, eq=False)
class Scenario:
    """A planning task read from a scenario file, in the API's units (SI, radians).

    ``hp.plan(**s.plan_arguments())`` plans it.

    Attributes
    ----------
    name : str
        ``[scenario] name``, by default the file's stem.
    robot : Robot
        It carries the link boxes obstacles are measured from: the file's ``[[links]]``, else
        the model's boxes, else (with obstacles) the URDF's collision elements enclosed in
        boxes.
    via : (n, dof) numpy.ndarray
        Via-points in radians (metres for prismatic joints), read-only.
    limits : Limits
        SI; ``position`` is always set (the file's, else the robot's joint limits).
    obstacles : tuple
        :mod:`hybridplan.collision.shapes`, metres, world frame at the robot base.
    config : PlannerConfig
    units : {"deg", "rad"}
        The unit the file used for joint angles (for writing results back in it).
    joint_names : tuple of str
        ``robot.joint_names``.
    source : Path or None
        The file read, as given to :func:`load_scenario`.
    """

    name: str
    robot: Robot
    via: np.ndarray
    limits: Limits
    obstacles: tuple
    config: PlannerConfig
    units: str
    joint_names: tuple[str, ...]
    source: Path | None

    def plan_arguments(self) -> dict[str, Any]:
        """The scenario as :func:`hybridplan.plan` keyword arguments (``via``, ``obstacles``,
        ``limits``, ``robot``, ``config``)."""
        return dict(
            via=self.via,
            obstacles=self.obstacles,
            limits=self.limits,
            robot=self.robot,
            config=self.config,
        )


def load_scenario(path: str | PathLike[str]) -> Scenario:
    """Read a scenario TOML file.

    Relative paths inside it (``robot.urdf``, ``robot.package_dirs``) are resolved against the
    file's directory.

    Raises
    ------
    ScenarioError
        If the file is not a regular file of at most :data:`MAX_SCENARIO_BYTES`, not UTF-8, not
        valid TOML or not a valid scenario.
    OSError
        If the file cannot be read.
    """
    source = Path(path)
    # A device or a pipe (/dev/zero) would be read without end: regular files only, and no
    # more of them than a scenario can sensibly hold.
    if not stat.S_ISREG(source.stat().st_mode):
        raise ScenarioError(f"{source}: not a regular file (a scenario is a TOML text file)")
    with source.open("rb") as f:
        raw = f.read(MAX_SCENARIO_BYTES + 1)
    if len(raw) > MAX_SCENARIO_BYTES:
        raise ScenarioError(
            f"{source}: larger than {MAX_SCENARIO_BYTES // 2**20} MiB, the most a scenario file "
            "may hold"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{source}: not UTF-8 text (byte {raw[exc.start]:#04x} at offset {exc.start}); TOML "
            "files are UTF-8"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: invalid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(
            f"{source}: invalid TOML: arrays or tables nested too deeply to read"
        ) from None
    return parse_scenario(data, source)


def parse_scenario(data: dict, source: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from the parsed TOML ``data`` (a dict as :mod:`tomllib` gives).

    ``source`` names the file in messages and anchors relative paths; without it they are
    resolved against the current directory.
    """
    r = KeyReader(source)
    top = r.table("", data, _SECTIONS, _REQUIRED_SECTIONS)
    head = r.table("scenario", top["scenario"], ("name", "units"), ("units",))
    units = r.choice("scenario.units", head["units"], UNITS)
    default_name = source.stem if source is not None else "scenario"
    name = r.string("scenario.name", head.get("name", default_name))
    robot = _robot(r, top["robot"], units)
    # deg -> rad for revolute joints only: a prismatic joint's positions are metres in any file.
    scale = np.where(robot.prismatic | (units != "deg"), 1.0, math.pi / 180)
    limits = _limits(r, top["limits"], robot, scale)
    via = _via(r, top["via"], robot, scale, limits, units)
    config = _planner(r, top.get("planner", {}), scale, via.shape[0] - 2)
    obstacles = _obstacles(r, top.get("obstacles", []))
    if "links" in top:
        robot = robot.with_links(_links(r, top["links"], robot))
    if obstacles and not robot.links:
        raise r.error(
            "links",
            f"the robot {robot.name!r} carries no link boxes (robot.collision = false, or its "
            "URDF has no collision element on a moving link); obstacles need [[links]] (name, "
            "joint, half_extents, placement_xyz, placement_rpy) or collision elements",
        )
    return Scenario(
        name=name,
        robot=robot,
        via=via,
        limits=limits,
        obstacles=obstacles,
        config=config,
        units=units,
        joint_names=robot.joint_names,
        source=source,
    )


def rpy_matrix(rpy: object) -> np.ndarray:
    """The URDF rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` of ``rpy = (roll, pitch, yaw)``, rad."""
    r, p, y = (float(v) for v in np.asarray(rpy, dtype=float))
    return np.asarray(pin.rpy.rpyToMatrix(r, p, y), dtype=float)


# --------------------------------------------------------------------------- sections


def _robot(r: KeyReader, value: object, units: str) -> Robot:
    """The robot, loaded whole (its URDF's meshes too) so that a missing file or mesh is
    reported when the scenario is read."""
    keys = ("model", "urdf", "package_dirs", "name", "collision", "lock", "srdf", "geometry")
    t = r.table("robot", value, keys)
    geometry = r.choice("robot.geometry", t.get("geometry", "boxes"), GEOMETRIES)
    if ("model" in t) == ("urdf" in t):
        raise r.error("robot", "expected exactly one of 'model' or 'urdf'")
    if "model" in t:
        for k in ("package_dirs", "name", "collision", "srdf"):
            if k in t:
                raise r.error(f"robot.{k}", "only allowed with 'urdf'")
        choices = ("puma560", *ARMS)
        model = r.choice("robot.model", t["model"], choices)
        if model == "puma560":
            if "lock" in t:
                raise r.error("robot.lock", "the puma560 has no joints to lock")
            if "geometry" in t:
                raise r.error("robot.geometry", "the puma560 has its own link boxes (eq. 13)")
            return r.build("robot.model", puma560)
        urdf = r.build("robot.model", arm_files, model)[0]
        lock = _lock(r, t.get("lock", {}), urdf, units)
        return r.build("robot.model", example_robot, model, lock, geometry=geometry)
    urdf = r.path("robot.urdf", t["urdf"])
    if not urdf.is_file():
        raise r.error("robot.urdf", f"file not found: {urdf}")
    dirs = t.get("package_dirs", [])
    if not isinstance(dirs, list):
        raise r.error("robot.package_dirs", f"expected an array, found {describe(dirs)}")
    packages = [r.path(f"robot.package_dirs[{i}]", d) for i, d in enumerate(dirs)]
    name = r.string("robot.name", t["name"]) if "name" in t else None
    srdf = r.path("robot.srdf", t["srdf"]) if "srdf" in t else None
    if srdf is not None and not srdf.is_file():
        raise r.error("robot.srdf", f"file not found: {srdf}")
    lock = _lock(r, t.get("lock", {}), urdf, units)
    robot = r.build("robot.urdf", Robot.from_urdf, urdf, packages, name, lock=lock, srdf=srdf)
    collision = t.get("collision", True)
    if not isinstance(collision, bool):
        raise r.error("robot.collision", f"expected true or false, found {describe(collision)}")
    if not collision:
        return robot
    boxes = r.build("robot.urdf", urdf_link_boxes, robot, urdf, packages, False, geometry)
    return robot.with_links(boxes)


def _lock(r: KeyReader, value: object, urdf: Path, units: str) -> dict[str, float]:
    """``robot.lock``: joint name -> value, in the scenario's units for revolute and continuous
    joints and in metres for prismatic ones; returned in SI."""
    if not isinstance(value, dict):
        raise r.error("robot.lock", f"expected a table of joint = value, found {describe(value)}")
    types = r.build("robot.urdf", joint_types, urdf)
    out = {}
    for name, number in value.items():
        if name not in types:
            raise r.error(
                f"robot.lock.{name}", f"the URDF has no such joint; its joints: {list(types)}"
            )
        angle = types[name] in ("revolute", "continuous") and units == "deg"
        out[name] = r.number(f"robot.lock.{name}", number) * (math.pi / 180 if angle else 1.0)
    return out


def _limits(r: KeyReader, value: object, robot: Robot, scale: np.ndarray) -> Limits:
    dof = robot.dof
    keys = ("velocity", "acceleration", "jerk", "position", "joints")
    t = r.table("limits", value, keys)
    one = "(one per joint)"
    position = np.array(robot.position_limits, dtype=float)
    if "joints" in t:
        lists = [k for k in keys[:4] if k in t]
        if lists:
            raise r.error(
                "limits", f"give per-joint lists or limits.joints, not both (found {lists})"
            )
        vel, acc, jerk, position = _moveit(r, t["joints"], robot, position / scale[:, None])
    else:
        for k in keys[:3]:
            if k not in t:
                raise r.error(f"limits.{k}", "missing required key")
        vel = r.numbers("limits.velocity", t["velocity"], dof, one, positive=True)
        acc = r.numbers("limits.acceleration", t["acceleration"], dof, one, positive=True)
        jerk = r.numbers("limits.jerk", t["jerk"], dof, one, positive=True)
        if "position" in t:
            position = _position(r, "limits.position", t["position"], dof)
        else:
            position = position / scale[:, None]
    return r.build(
        "limits",
        Limits,
        vel * scale,
        acc * scale,
        jerk * scale,
        position * scale[:, None],
    )


def _position(r: KeyReader, key: str, value: object, dof: int) -> np.ndarray:
    """``(dof, 2)`` from ``dof`` symmetric bounds or ``dof`` ``[lo, hi]`` pairs."""
    if isinstance(value, list) and value and all(isinstance(v, list) for v in value):
        if len(value) != dof:
            raise r.error(key, f"expected {dof} [lower, upper] pairs, found {len(value)}")
        pairs = [r.numbers(f"{key}[{i}]", v, 2, "[lower, upper]") for i, v in enumerate(value)]
        for i, (lo, hi) in enumerate(pairs):
            if lo >= hi:
                raise r.error(f"{key}[{i}]", f"expected lower < upper, found [{lo:g}, {hi:g}]")
        return np.array(pairs)
    half = r.numbers(
        key, value, dof, "(|q| bounds, one per joint) or [lower, upper] pairs", positive=True
    )
    return np.column_stack([-half, half])


def _moveit(
    r: KeyReader, value: object, robot: Robot, position: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """MoveIt's ``joint_limits.yaml`` layout, one table per joint name."""
    names = robot.joint_names
    t = r.table("limits.joints", value, names, names)
    out = np.empty((3, robot.dof))
    position = position.copy()
    for j, name in enumerate(names):
        key = f"limits.joints.{name}"
        jt = r.table(key, t[name], _MOVEIT_KEYS)
        for row, kind in enumerate(("velocity", "acceleration", "jerk")):
            flag = jt.get(f"has_{kind}_limits", True)
            if r.like(f"{key}.has_{kind}_limits", flag, True) is False:
                raise r.error(
                    f"{key}.has_{kind}_limits",
                    f"hybridplan needs a {kind} limit for every joint; found false",
                )
            if f"max_{kind}" not in jt:
                raise r.error(f"{key}.max_{kind}", "missing required key")
            out[row, j] = r.number(f"{key}.max_{kind}", jt[f"max_{kind}"], positive=True)
        bounded = r.like(f"{key}.has_position_limits", jt.get("has_position_limits", True), True)
        given = [k for k in ("min_position", "max_position") if k in jt]
        if given and (len(given) == 1 or not bounded):
            why = "needs both min_position and max_position"
            if not bounded:
                why = "has_position_limits = false but position limits given"
            raise r.error(f"{key}.{given[0]}", why)
        if given:
            lo, hi = (r.number(f"{key}.{k}", jt[k]) for k in ("min_position", "max_position"))
            if lo >= hi:
                raise r.error(
                    f"{key}.min_position",
                    f"expected min_position < max_position, found {lo:g} >= {hi:g}",
                )
            position[j] = lo, hi
    return out[0], out[1], out[2], position


def _via(
    r: KeyReader, value: object, robot: Robot, scale: np.ndarray, limits: Limits, units: str
) -> np.ndarray:
    if not isinstance(value, list):
        raise r.error("via", f"expected an array of via-points, found {describe(value)}")
    if len(value) < 2:
        raise r.error("via", f"expected at least 2 via-points, found {len(value)}")
    rows = []
    one = "(one per joint)"
    for i, point in enumerate(value):
        if isinstance(point, dict):
            key = f"via[{i}].q"
            q = r.table(f"via[{i}]", point, ("q",), ("q",))["q"]
        else:
            key, q = f"via[{i}]", point
        rows.append(r.numbers(key, q, robot.dof, one) * scale)
    via = np.array(rows)
    assert limits.position is not None  # _limits always fills in the position bounds
    lower, upper = limits.position[:, 0], limits.position[:, 1]
    outside = (via < lower) | (via > upper)
    if outside.any():
        i, j = (int(k) for k in np.argwhere(outside)[0])
        key = f"via[{i}].q[{j}]" if isinstance(value[i], dict) else f"via[{i}][{j}]"
        unit = "m" if robot.prismatic[j] else units
        s = scale[j]
        raise r.error(
            key,
            f"{via[i, j] / s:.6g} {unit} is outside the position limits "
            f"[{lower[j] / s:.6g}, {upper[j] / s:.6g}] {unit} of joint "
            f"{robot.joint_names[j]!r}",
        )
    via.setflags(write=False)
    return via


def _shape(r: KeyReader, value: object, scale: np.ndarray, inner: int) -> ShapeConfig:
    """``[planner.shape]``: ``steps``, ``points`` and ``tolerance`` in the scenario's units (one
    number, one per intermediate via-point, or one list per intermediate via-point with one
    number per joint), stored per via-point and joint (``(inner, dof)``) in radians (metres
    for prismatic joints)."""
    key = "planner.shape"
    t = r.table(key, value, ("steps", "points", "tolerance"))
    kwargs: dict[str, object] = {}
    for k in ("steps", "points"):
        if k in t:
            kwargs[k] = r.like(f"{key}.{k}", t[k], getattr(ShapeConfig, k))
    if "tolerance" in t:
        tol = t["tolerance"]
        if isinstance(tol, list) and tol and isinstance(tol[0], list):
            if len(tol) != inner:
                raise r.error(
                    f"{key}.tolerance",
                    f"expected {inner} lists (one per intermediate via-point), found {len(tol)}",
                )
            rows = [
                r.numbers(f"{key}.tolerance[{i}]", row, scale.size, "(one per joint)")
                for i, row in enumerate(tol)
            ]
            kwargs["tolerance"] = np.array(rows) * scale
        elif isinstance(tol, list):
            values = r.numbers(f"{key}.tolerance", tol, inner, "(one per intermediate via-point)")
            kwargs["tolerance"] = np.asarray(values)[:, None] * scale
        else:
            kwargs["tolerance"] = np.full((inner, scale.size), r.number(f"{key}.tolerance", tol))
            kwargs["tolerance"] = kwargs["tolerance"] * scale
    return r.build(key, ShapeConfig, **kwargs)


def _planner(r: KeyReader, value: object, scale: np.ndarray, inner: int) -> PlannerConfig:
    defaults = {
        f.name: f.default for f in fields(PlannerConfig) if f.name not in ("swarm", "shape")
    }
    allowed = ("swarm", *defaults, "shape")
    t = r.table("planner", value, allowed)
    kwargs: dict[str, object] = {}
    for k, v in t.items():
        key = f"planner.{k}"
        if k == "swarm":
            kwargs[k] = r.dataclass_table(key, v, SwarmConfig)
        elif k == "shape":
            kwargs[k] = _shape(r, v, scale, inner)
        elif k == "interval_bounds":
            kwargs[k] = tuple(r.numbers(key, v, 2, "(low, high) in seconds", positive=True))
        elif k == "refine":
            if isinstance(v, dict):
                kwargs[k] = r.dataclass_table(key, v, RefineConfig)
            else:
                kwargs[k] = r.choice(key, v, REFINE_MODES)
        elif k == "virtual_points":
            kwargs[k] = r.choice(key, v, ("free", "midpoint"))
        elif k == "select":
            kwargs[k] = r.build(key, Selection.parse, r.string(key, v))
        elif k == "workers":
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                raise r.error(
                    key, f"expected a number of worker processes >= 1, found {describe(v)}"
                )
            kwargs[k] = v
        else:
            kwargs[k] = r.like(key, v, defaults[k])
    return r.build("planner", PlannerConfig, **kwargs)


def _obstacles(r: KeyReader, value: object) -> tuple:
    if not isinstance(value, list):
        raise r.error(
            "obstacles",
            f"expected an array of tables ([[obstacles]]), found {describe(value)}",
        )
    out = []
    for i, item in enumerate(value):
        key = f"obstacles[{i}]"
        if not isinstance(item, dict):
            raise r.error(key, f"expected a table, found {describe(item)}")
        if "shape" not in item:
            raise r.error(f"{key}.shape", f"missing required key ({', '.join(_SHAPE_KEYS)})")
        shape = r.choice(f"{key}.shape", item["shape"], tuple(_SHAPE_KEYS))
        allowed = _SHAPE_KEYS[shape]
        t = r.table(key, item, allowed, tuple(k for k in allowed if k != "rpy"))
        center = r.numbers(f"{key}.center", t["center"], 3, "(x, y, z) in metres")
        if shape == "sphere":
            radius = r.number(f"{key}.radius", t["radius"], positive=True, unit="metres")
            out.append(r.build(key, Sphere, radius=radius, center=center))
            continue
        rotation = (
            rpy_matrix(r.numbers(f"{key}.rpy", t["rpy"], 3, "(roll, pitch, yaw) in rad"))
            if "rpy" in t
            else None
        )
        if shape == "box":
            size = r.numbers(
                f"{key}.size", t["size"], 3, "(full edge lengths in metres)", positive=True
            )
            out.append(r.build(key, Box, size=size, center=center, rotation=rotation))
            continue
        radius = r.number(f"{key}.radius", t["radius"], positive=True, unit="metres")
        length = r.number(f"{key}.length", t["length"], positive=True, unit="metres")
        cls = Cylinder if shape == "cylinder" else Capsule
        out.append(
            r.build(key, cls, radius=radius, length=length, center=center, rotation=rotation)
        )
    return tuple(out)


def _links(r: KeyReader, value: object, robot: Robot) -> tuple[LinkBox, ...]:
    if not isinstance(value, list) or not value:
        raise r.error(
            "links",
            f"expected a non-empty array of tables ([[links]]), found {describe(value)}",
        )
    allowed = ("name", "joint", "half_extents", "placement_xyz", "placement_rpy", "radius", "core")
    out = []
    for i, item in enumerate(value):
        key = f"links[{i}]"
        t = r.table(key, item, allowed, ("name", "joint", "half_extents"))
        name = r.string(f"{key}.name", t["name"])
        joint = t["joint"]
        if isinstance(joint, str) and joint in robot.joint_names:
            joint = robot.joint_names.index(joint)
        elif not (isinstance(joint, int) and not isinstance(joint, bool)) or not (
            0 <= joint < robot.dof
        ):
            raise r.error(
                f"{key}.joint",
                f"expected a joint index in 0..{robot.dof - 1} or one of the joint names "
                f"{list(robot.joint_names)}, found {describe(joint)}",
            )
        half = r.numbers(f"{key}.half_extents", t["half_extents"], 3, "(metres)", positive=True)
        xyz = r.numbers(f"{key}.placement_xyz", t.get("placement_xyz", [0, 0, 0]), 3, "(m)")
        rpy = r.numbers(f"{key}.placement_rpy", t.get("placement_rpy", [0, 0, 0]), 3, "(rad)")
        placement = np.eye(4)
        placement[:3, :3] = rpy_matrix(rpy)
        placement[:3, 3] = xyz
        rounding: dict[str, object] = {}
        if ("radius" in t) != ("core" in t):
            raise r.error(key, "rounded edges take both 'radius' and 'core' (metres)")
        if "radius" in t:
            rounding["radius"] = r.number(f"{key}.radius", t["radius"], positive=True, unit="m")
            rounding["core"] = r.numbers(f"{key}.core", t["core"], 3, "(metres)", positive=True)
        out.append(r.build(key, LinkBox, name, joint, half, placement, **rounding))
    names = [b.name for b in out]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise r.error("links", f"link names must be unique, found {dup!r} twice")
    return tuple(out)
