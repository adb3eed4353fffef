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

import difflib
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, fields
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .config import Limits, PlannerConfig, RefineConfig, SwarmConfig
from .errors import InvalidInput
from .geometry import Box, Capsule, Cylinder, LinkBox, Sphere, puma560_link_boxes
from .robot import Robot, puma560
from .urdf import ur5, urdf_link_boxes

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_scenario"]

UNITS = ("deg", "rad")
# Built-in models: the robot and the boxes enclosing its moving links.
MODELS = {"puma560": lambda: (puma560(), puma560_link_boxes()), "ur5": ur5}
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


class ScenarioError(InvalidInput):
    """A scenario file is malformed: the message names the file, the key path and what was
    expected against what was found."""


@dataclass(frozen=True, eq=False)
class Scenario:
    """A planning task read from a scenario file, in the API's units (SI, radians).

    ``hp.plan(**s.plan_arguments())`` plans it.

    Attributes
    ----------
    name : str
        ``[scenario] name``, by default the file's stem.
    robot : Robot
    via : (n, dof) numpy.ndarray
        Via-points in radians (metres for prismatic joints), read-only.
    limits : Limits
        SI; ``position`` is always set (the file's, else the robot's joint limits).
    obstacles : tuple
        :mod:`hybridplan.geometry` shapes, metres, world frame at the robot base.
    links : tuple of LinkBox or None
        The file's ``[[links]]``, else the PUMA560's boxes for ``model = "puma560"``, else None.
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
    links: tuple[LinkBox, ...] | None
    config: PlannerConfig
    units: str
    joint_names: tuple[str, ...]
    source: Path | None

    def plan_arguments(self) -> dict[str, Any]:
        """The scenario as :func:`hybridplan.plan` keyword arguments (``via``, ``obstacles``,
        ``limits``, ``robot``, ``config``, ``links``)."""
        return dict(
            via=self.via,
            obstacles=self.obstacles,
            limits=self.limits,
            robot=self.robot,
            config=self.config,
            links=self.links,
        )


def load_scenario(path: str | PathLike[str]) -> Scenario:
    """Read a scenario TOML file.

    Relative paths inside it (``robot.urdf``, ``robot.package_dirs``) are resolved against the
    file's directory.

    Raises
    ------
    ScenarioError
        If the file is not valid TOML or not a valid scenario.
    OSError
        If the file cannot be read.
    """
    source = Path(path)
    with source.open("rb") as f:
        try:
            data = tomllib.load(f)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{source}: invalid TOML: {exc}") from None
    return parse_scenario(data, source)


def parse_scenario(data: dict, source: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from the parsed TOML ``data`` (a dict as :mod:`tomllib` gives).

    ``source`` names the file in messages and anchors relative paths; without it they are
    resolved against the current directory.
    """
    p = _Parser(source)
    top = p.table("", data, _SECTIONS, _REQUIRED_SECTIONS)
    head = p.table("scenario", top["scenario"], ("name", "units"), ("units",))
    units = p.choice("scenario.units", head["units"], UNITS)
    default_name = source.stem if source is not None else "scenario"
    name = p.string("scenario.name", head.get("name", default_name))
    robot, default_links = p.robot(top["robot"])
    # deg -> rad for revolute joints only: a prismatic joint's positions are metres in any file.
    scale = np.where(robot.prismatic | (units != "deg"), 1.0, math.pi / 180)
    limits = p.limits(top["limits"], robot, scale)
    via = p.via(top["via"], robot, scale, limits, units)
    config = p.planner(top.get("planner", {}))
    obstacles = p.obstacles(top.get("obstacles", []))
    if "links" in top:
        links = p.links(top["links"], robot)
    elif default_links is not None and ("model" in top["robot"] or obstacles):
        links = default_links()  # a URDF's meshes are read only when obstacles need them
    else:
        links = None
    if obstacles and links is None:
        raise p.error(
            "links",
            f"the robot {robot.name!r} has no default link boxes; obstacles need [[links]] "
            "(name, joint, half_extents, placement_xyz, placement_rpy) or robot.collision = true",
        )
    return Scenario(
        name=name,
        robot=robot,
        via=via,
        limits=limits,
        obstacles=obstacles,
        links=links,
        config=config,
        units=units,
        joint_names=robot.joint_names,
        source=source,
    )


def rpy_matrix(rpy: object) -> np.ndarray:
    """The URDF rotation ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` of ``rpy = (roll, pitch, yaw)``, rad."""
    r, p, y = (float(v) for v in np.asarray(rpy, dtype=float))
    return np.asarray(pin.rpy.rpyToMatrix(r, p, y), dtype=float)


def _describe(value: object) -> str:
    """What a TOML value is, for "found ..." in messages."""
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"number {value!r}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    return type(value).__name__


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class _Parser:
    """The checks, each raising a :class:`ScenarioError` that names the file and key path."""

    def __init__(self, source: Path | None):
        self.source = source
        self.label = str(source) if source is not None else "<scenario>"
        self.base = source.parent if source is not None else Path.cwd()

    def error(self, key: str, message: str) -> ScenarioError:
        where = f"{key}: " if key else ""
        return ScenarioError(f"{self.label}: {where}{message}")

    # --- generic values ------------------------------------------------------------------

    def table(
        self, key: str, value: object, allowed: tuple[str, ...], required: tuple[str, ...] = ()
    ) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.error(key, f"expected a table, found {_describe(value)}")
        for k in value:
            if k not in allowed:
                close = difflib.get_close_matches(k, allowed, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise self.error(_join(key, k), f"unknown key{hint}; allowed: {', '.join(allowed)}")
        for k in required:
            if k not in value:
                what = "section" if not key else "key"
                # A top-level key written after a [table] header lands in that table.
                inside = [
                    _join(_join(key, t), k)
                    for t, sub in value.items()
                    if isinstance(sub, dict) and k in sub
                ]
                hint = (
                    f" (found {inside[0]}: a top-level key must come before the first [table] "
                    "header)"
                    if inside
                    else ""
                )
                raise self.error(_join(key, k), f"missing required {what}{hint}")
        return value

    def number(self, key: str, value: object, *, positive: bool = False, unit: str = "") -> float:
        what = "a positive number" if positive else "a number"
        what += f" ({unit})" if unit else ""
        if not _is_number(value):
            raise self.error(key, f"expected {what}, found {_describe(value)}")
        x = float(value)
        if not math.isfinite(x) or (positive and x <= 0):
            raise self.error(key, f"expected {what}, found {value!r}")
        return x

    def numbers(
        self, key: str, value: object, n: int, what: str, *, positive: bool = False
    ) -> np.ndarray:
        if not isinstance(value, list) or len(value) != n:
            found = f"{len(value)}" if isinstance(value, list) else _describe(value)
            raise self.error(key, f"expected {n} numbers {what}, found {found}")
        return np.array(
            [self.number(f"{key}[{i}]", v, positive=positive) for i, v in enumerate(value)]
        )

    def string(self, key: str, value: object) -> str:
        if not isinstance(value, str) or not value:
            raise self.error(key, f"expected a non-empty string, found {_describe(value)}")
        return value

    def choice(self, key: str, value: object, choices: tuple[str, ...]) -> str:
        if value not in choices or not isinstance(value, str):
            options = ", ".join(repr(c) for c in choices)
            raise self.error(key, f"expected one of {options}, found {_describe(value)}")
        return value

    def like(self, key: str, value: object, default: object) -> object:
        """``value`` checked to have the TOML type of a dataclass field's ``default``."""
        if isinstance(default, bool):
            ok, what = isinstance(value, bool), "true or false"
        elif isinstance(default, int):
            ok, what = isinstance(value, int) and not isinstance(value, bool), "an integer"
        elif isinstance(default, float):
            ok, what = _is_number(value) and math.isfinite(value), "a finite number"
        else:
            ok, what = isinstance(value, str), "a string"
        if not ok:
            raise self.error(key, f"expected {what}, found {_describe(value)}")
        return value

    def build(self, key: str, factory: Any, *args: object, **kwargs: object) -> Any:
        """Call a library constructor, re-raising its validation error with the key path."""
        try:
            return factory(*args, **kwargs)
        except InvalidInput as exc:
            raise self.error(key, str(exc)) from exc

    def path(self, key: str, value: object) -> Path:
        p = Path(self.string(key, value))
        return p if p.is_absolute() else self.base / p

    # --- sections --------------------------------------------------------------------------

    def robot(self, value: object) -> tuple[Robot, Callable[[], tuple[LinkBox, ...]] | None]:
        """The robot, and how to make its default link boxes (``None``: it has none)."""
        t = self.table("robot", value, ("model", "urdf", "package_dirs", "name", "collision"))
        if ("model" in t) == ("urdf" in t):
            raise self.error("robot", "expected exactly one of 'model' or 'urdf'")
        if "model" in t:
            for k in ("package_dirs", "name", "collision"):
                if k in t:
                    raise self.error(f"robot.{k}", "only allowed with 'urdf'")
            make = MODELS[self.choice("robot.model", t["model"], tuple(MODELS))]
            robot, links = self.build("robot.model", make)
            return robot, lambda: links
        urdf = self.path("robot.urdf", t["urdf"])
        if not urdf.is_file():
            raise self.error("robot.urdf", f"file not found: {urdf}")
        dirs = t.get("package_dirs", [])
        if not isinstance(dirs, list):
            raise self.error("robot.package_dirs", f"expected an array, found {_describe(dirs)}")
        packages = [self.path(f"robot.package_dirs[{i}]", d) for i, d in enumerate(dirs)]
        name = self.string("robot.name", t["name"]) if "name" in t else None
        robot = self.build("robot.urdf", Robot.from_urdf, urdf, packages, name)
        collision = t.get("collision", True)
        if not isinstance(collision, bool):
            raise self.error(
                "robot.collision", f"expected true or false, found {_describe(collision)}"
            )
        if not collision:
            return robot, None
        return robot, lambda: self.build("robot.urdf", urdf_link_boxes, robot, urdf, packages)

    def limits(self, value: object, robot: Robot, scale: np.ndarray) -> Limits:
        dof = robot.dof
        keys = ("velocity", "acceleration", "jerk", "position", "joints")
        t = self.table("limits", value, keys)
        one = "(one per joint)"
        position = np.array(robot.position_limits, dtype=float)
        if "joints" in t:
            lists = [k for k in keys[:4] if k in t]
            if lists:
                raise self.error(
                    "limits", f"give per-joint lists or limits.joints, not both (found {lists})"
                )
            vel, acc, jerk, position = self.moveit(t["joints"], robot, position / scale[:, None])
        else:
            for k in keys[:3]:
                if k not in t:
                    raise self.error(f"limits.{k}", "missing required key")
            vel = self.numbers("limits.velocity", t["velocity"], dof, one, positive=True)
            acc = self.numbers("limits.acceleration", t["acceleration"], dof, one, positive=True)
            jerk = self.numbers("limits.jerk", t["jerk"], dof, one, positive=True)
            if "position" in t:
                position = self.position("limits.position", t["position"], dof)
            else:
                position = position / scale[:, None]
        return self.build(
            "limits",
            Limits,
            vel * scale,
            acc * scale,
            jerk * scale,
            position * scale[:, None],
        )

    def position(self, key: str, value: object, dof: int) -> np.ndarray:
        """``(dof, 2)`` from ``dof`` symmetric bounds or ``dof`` ``[lo, hi]`` pairs."""
        if isinstance(value, list) and value and all(isinstance(v, list) for v in value):
            if len(value) != dof:
                raise self.error(key, f"expected {dof} [lower, upper] pairs, found {len(value)}")
            pairs = [
                self.numbers(f"{key}[{i}]", v, 2, "[lower, upper]") for i, v in enumerate(value)
            ]
            for i, (lo, hi) in enumerate(pairs):
                if lo >= hi:
                    raise self.error(
                        f"{key}[{i}]", f"expected lower < upper, found [{lo:g}, {hi:g}]"
                    )
            return np.array(pairs)
        half = self.numbers(
            key, value, dof, "(|q| bounds, one per joint) or [lower, upper] pairs", positive=True
        )
        return np.column_stack([-half, half])

    def moveit(
        self, value: object, robot: Robot, position: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """MoveIt's ``joint_limits.yaml`` layout, one table per joint name."""
        names = robot.joint_names
        t = self.table("limits.joints", value, names, names)
        out = np.empty((3, robot.dof))
        position = position.copy()
        for j, name in enumerate(names):
            key = f"limits.joints.{name}"
            jt = self.table(key, t[name], _MOVEIT_KEYS)
            for row, kind in enumerate(("velocity", "acceleration", "jerk")):
                flag = jt.get(f"has_{kind}_limits", True)
                if self.like(f"{key}.has_{kind}_limits", flag, True) is False:
                    raise self.error(
                        f"{key}.has_{kind}_limits",
                        f"hybridplan needs a {kind} limit for every joint; found false",
                    )
                if f"max_{kind}" not in jt:
                    raise self.error(f"{key}.max_{kind}", "missing required key")
                out[row, j] = self.number(f"{key}.max_{kind}", jt[f"max_{kind}"], positive=True)
            bounded = self.like(
                f"{key}.has_position_limits", jt.get("has_position_limits", True), True
            )
            given = [k for k in ("min_position", "max_position") if k in jt]
            if given and (len(given) == 1 or not bounded):
                why = "needs both min_position and max_position"
                if not bounded:
                    why = "has_position_limits = false but position limits given"
                raise self.error(f"{key}.{given[0]}", why)
            if given:
                lo, hi = (
                    self.number(f"{key}.{k}", jt[k]) for k in ("min_position", "max_position")
                )
                if lo >= hi:
                    raise self.error(
                        f"{key}.min_position",
                        f"expected min_position < max_position, found {lo:g} >= {hi:g}",
                    )
                position[j] = lo, hi
        return out[0], out[1], out[2], position

    def via(
        self, value: object, robot: Robot, scale: np.ndarray, limits: Limits, units: str
    ) -> np.ndarray:
        if not isinstance(value, list):
            raise self.error("via", f"expected an array of via-points, found {_describe(value)}")
        if len(value) < 2:
            raise self.error("via", f"expected at least 2 via-points, found {len(value)}")
        rows = []
        one = "(one per joint)"
        for i, point in enumerate(value):
            if isinstance(point, dict):
                key = f"via[{i}].q"
                q = self.table(f"via[{i}]", point, ("q",), ("q",))["q"]
            else:
                key, q = f"via[{i}]", point
            rows.append(self.numbers(key, q, robot.dof, one) * scale)
        via = np.array(rows)
        lower, upper = limits.position[:, 0], limits.position[:, 1]
        outside = (via < lower) | (via > upper)
        if outside.any():
            i, j = (int(k) for k in np.argwhere(outside)[0])
            key = f"via[{i}].q[{j}]" if isinstance(value[i], dict) else f"via[{i}][{j}]"
            unit = "m" if robot.prismatic[j] else units
            s = scale[j]
            raise self.error(
                key,
                f"{via[i, j] / s:.6g} {unit} is outside the position limits "
                f"[{lower[j] / s:.6g}, {upper[j] / s:.6g}] {unit} of joint "
                f"{robot.joint_names[j]!r}",
            )
        via.setflags(write=False)
        return via

    def planner(self, value: object) -> PlannerConfig:
        defaults = {f.name: f.default for f in fields(PlannerConfig) if f.name != "swarm"}
        allowed = ("swarm", *defaults)
        t = self.table("planner", value, allowed)
        kwargs: dict[str, object] = {}
        for k, v in t.items():
            key = f"planner.{k}"
            if k == "swarm":
                kwargs[k] = self.dataclass_table(key, v, SwarmConfig)
            elif k == "interval_bounds":
                kwargs[k] = tuple(self.numbers(key, v, 2, "(low, high) in seconds", positive=True))
            elif k == "refine":
                if isinstance(v, dict):
                    kwargs[k] = self.dataclass_table(key, v, RefineConfig)
                else:
                    kwargs[k] = self.choice(key, v, REFINE_MODES)
            elif k == "virtual_points":
                kwargs[k] = self.choice(key, v, ("free", "midpoint"))
            elif k == "parallel":
                if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                    raise self.error(
                        key, f"expected a number of worker processes >= 1, found {_describe(v)}"
                    )
                kwargs[k] = v
            else:
                kwargs[k] = self.like(key, v, defaults[k])
        return self.build("planner", PlannerConfig, **kwargs)

    def dataclass_table(self, key: str, value: object, cls: type) -> object:
        defaults = {f.name: f.default for f in fields(cls)}
        t = self.table(key, value, tuple(defaults))
        kwargs = {k: self.like(f"{key}.{k}", v, defaults[k]) for k, v in t.items()}
        return self.build(key, cls, **kwargs)

    def obstacles(self, value: object) -> tuple:
        if not isinstance(value, list):
            raise self.error(
                "obstacles",
                f"expected an array of tables ([[obstacles]]), found {_describe(value)}",
            )
        out = []
        for i, item in enumerate(value):
            key = f"obstacles[{i}]"
            if not isinstance(item, dict):
                raise self.error(key, f"expected a table, found {_describe(item)}")
            if "shape" not in item:
                raise self.error(f"{key}.shape", f"missing required key ({', '.join(_SHAPE_KEYS)})")
            shape = self.choice(f"{key}.shape", item["shape"], tuple(_SHAPE_KEYS))
            allowed = _SHAPE_KEYS[shape]
            t = self.table(key, item, allowed, tuple(k for k in allowed if k != "rpy"))
            center = self.numbers(f"{key}.center", t["center"], 3, "(x, y, z) in metres")
            if shape == "sphere":
                radius = self.number(f"{key}.radius", t["radius"], positive=True, unit="metres")
                out.append(self.build(key, Sphere, radius=radius, center=center))
                continue
            rotation = (
                rpy_matrix(self.numbers(f"{key}.rpy", t["rpy"], 3, "(roll, pitch, yaw) in rad"))
                if "rpy" in t
                else None
            )
            if shape == "box":
                size = self.numbers(
                    f"{key}.size", t["size"], 3, "(full edge lengths in metres)", positive=True
                )
                out.append(self.build(key, Box, size=size, center=center, rotation=rotation))
                continue
            radius = self.number(f"{key}.radius", t["radius"], positive=True, unit="metres")
            length = self.number(f"{key}.length", t["length"], positive=True, unit="metres")
            cls = Cylinder if shape == "cylinder" else Capsule
            out.append(
                self.build(key, cls, radius=radius, length=length, center=center, rotation=rotation)
            )
        return tuple(out)

    def links(self, value: object, robot: Robot) -> tuple[LinkBox, ...]:
        if not isinstance(value, list) or not value:
            raise self.error(
                "links",
                f"expected a non-empty array of tables ([[links]]), found {_describe(value)}",
            )
        allowed = ("name", "joint", "half_extents", "placement_xyz", "placement_rpy")
        out = []
        for i, item in enumerate(value):
            key = f"links[{i}]"
            t = self.table(key, item, allowed, ("name", "joint", "half_extents"))
            name = self.string(f"{key}.name", t["name"])
            joint = t["joint"]
            if isinstance(joint, str) and joint in robot.joint_names:
                joint = robot.joint_names.index(joint)
            elif not (isinstance(joint, int) and not isinstance(joint, bool)) or not (
                0 <= joint < robot.dof
            ):
                raise self.error(
                    f"{key}.joint",
                    f"expected a joint index in 0..{robot.dof - 1} or one of the joint names "
                    f"{list(robot.joint_names)}, found {_describe(joint)}",
                )
            half = self.numbers(
                f"{key}.half_extents", t["half_extents"], 3, "(metres)", positive=True
            )
            xyz = self.numbers(f"{key}.placement_xyz", t.get("placement_xyz", [0, 0, 0]), 3, "(m)")
            rpy = self.numbers(
                f"{key}.placement_rpy", t.get("placement_rpy", [0, 0, 0]), 3, "(rad)"
            )
            placement = np.eye(4)
            placement[:3, :3] = rpy_matrix(rpy)
            placement[:3, 3] = xyz
            out.append(self.build(key, LinkBox, name, joint, half, placement))
        names = [b.name for b in out]
        if len(set(names)) != len(names):
            dup = next(n for n in names if names.count(n) > 1)
            raise self.error("links", f"link names must be unique, found {dup!r} twice")
        return tuple(out)


def _join(key: str, sub: str) -> str:
    return f"{key}.{sub}" if key else sub
