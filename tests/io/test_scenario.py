"""Scenario files: the shipped ones reproduce hybridplan.paper, and every malformed one says why."""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import DOCS, SCENARIOS

import hybridplan as hp
from hybridplan import paper
from hybridplan.io.scenario import (
    MAX_SCENARIO_BYTES,
    ScenarioError,
    load_scenario,
    parse_scenario,
    rpy_matrix,
)
from hybridplan.robot import puma560_link_boxes

PAPER = SCENARIOS / "paper.toml"
TINY = hp.SwarmConfig(size=8, iterations=4, repository=8)


def _fields(shape):
    """An obstacle as comparable plain values (shapes compare by identity)."""
    names = ("radius", "length", "size", "center", "rotation")
    return type(shape), {n: np.asarray(getattr(shape, n)) for n in names if hasattr(shape, n)}


def assert_same_obstacles(got, expected):
    assert len(got) == len(expected)
    for a, b in zip(got, expected):
        (ta, fa), (tb, fb) = _fields(a), _fields(b)
        assert ta is tb and fa.keys() == fb.keys()
        for k in fa:
            np.testing.assert_allclose(fa[k], fb[k], rtol=0, atol=1e-12)


def assert_same_limits(a: hp.Limits, b: hp.Limits):
    for k in ("velocity", "acceleration", "jerk", "position"):
        np.testing.assert_allclose(getattr(a, k), getattr(b, k), rtol=1e-12, atol=1e-12)


def assert_same_scenario(a, b):
    assert a.name == b.name and a.robot.name == b.robot.name
    np.testing.assert_allclose(a.via, b.via, rtol=0, atol=1e-12)
    assert_same_limits(a.limits, b.limits)
    assert_same_obstacles(a.obstacles, b.obstacles)
    assert a.config == b.config
    assert a.joint_names == b.joint_names


def write(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def paper_text(old="", new=""):
    text = PAPER.read_text()
    assert old in text, old
    return text.replace(old, new, 1)


# --- the shipped files ------------------------------------------------------------------------


def test_paper_file_is_the_paper_benchmark():
    s = load_scenario(PAPER)
    assert s.name == "paper" and s.units == "deg" and s.source == PAPER
    assert s.robot.name == "puma560" and s.joint_names == hp.puma560().joint_names
    np.testing.assert_allclose(s.via, paper.via(), rtol=0, atol=1e-12)
    assert_same_limits(s.limits, paper.limits())
    assert s.config.interval_bounds == paper.INTERVAL_BOUNDS
    assert s.config.swarm == hp.SwarmConfig() and s.config.seed == 0
    assert s.obstacles == ()
    assert [b.name for b in s.robot.links] == [b.name for b in puma560_link_boxes()]
    assert not s.via.flags.writeable


@pytest.mark.parametrize("key", ["a", "b", "c"])
def test_scene_files_are_the_paper_scenes(key):
    s = load_scenario(SCENARIOS / f"scene_{key}.toml")
    via, obstacles = paper.obstacle_scene(key)
    np.testing.assert_allclose(s.via, via, rtol=0, atol=1e-12)
    assert_same_obstacles(s.obstacles, obstacles)
    assert_same_limits(s.limits, paper.limits())


@pytest.mark.parametrize("name", ["paper", "scene_c"])
def test_plan_from_scenario_equals_direct_plan(name):
    path = SCENARIOS / f"{name}.toml"
    data = tomllib.loads(path.read_text())
    data["planner"]["swarm"] = {"size": 8, "iterations": 4, "repository": 8}
    data["planner"]["refine"] = "none"
    s = parse_scenario(data, path)
    assert s.config.swarm == TINY
    got = hp.plan(s.via, s.obstacles, limits=s.limits, robot=s.robot, config=s.config)
    via, obstacles = paper.obstacle_scene("c") if name == "scene_c" else (paper.via(), ())
    config = hp.PlannerConfig(swarm=TINY, seed=0, interval_bounds=paper.INTERVAL_BOUNDS)
    expected = hp.plan(via, obstacles, limits=paper.limits(), config=config)
    np.testing.assert_array_equal(got.front.intervals, expected.front.intervals)
    np.testing.assert_array_equal(got.front.objectives, expected.front.objectives)
    assert got.selected == expected.selected


# --- units and layouts ------------------------------------------------------------------------


def test_degrees_and_radians_give_the_same_scenario(tmp_path):
    deg = load_scenario(SCENARIOS / "scene_b.toml")
    rad = lambda xs: "[" + ", ".join(repr(math.radians(x)) for x in xs) + "]"  # noqa: E731
    rows = "\n".join(f"[[via]]\nq = {rad(q)}" for q in paper.VIA_DEG)
    text = f"""
[scenario]
name = "scene_b"
units = "rad"
[robot]
model = "puma560"
{rows}
[limits]
velocity = {rad(paper.VELOCITY_DEG)}
acceleration = {rad(paper.ACCELERATION_DEG)}
jerk = {rad(paper.JERK_DEG)}
position = {rad(paper.POSITION_DEG)}
[planner]
interval_bounds = [0.05, 5.0]
refine = "selected"
[[obstacles]]
shape = "sphere"
radius = 0.06
center = [-0.226, -0.362, -0.019]
[[obstacles]]
shape = "box"
size = [0.1, 0.1, 0.1]
center = [0.49, 0.11, 0.28]
"""
    s = load_scenario(write(tmp_path, text, "rad.toml"))
    assert s.units == "rad" and deg.units == "deg"
    assert_same_scenario(s, deg)


def without(pattern, text=None):
    """The paper file with the text matching the regex ``pattern`` removed."""
    text = PAPER.read_text() if text is None else text
    out, n = re.subn(pattern, "", text, count=1, flags=re.DOTALL)
    assert n == 1, pattern
    return out


VIA_TABLES = r"\[\[via\]\].*(?=\n\[limits\])"
LIMITS_TABLE = r"\[limits\].*?(?=\[planner\])"


def test_via_as_a_2d_array_and_position_pairs(tmp_path):
    # A top-level array must come before the first table header.
    text = f"via = {paper.VIA_DEG.tolist()}\n" + without(VIA_TABLES)
    text = text.replace(
        "position = [180, 180, 180, 180, 180, 180]", f"position = {[[-180, 180]] * 6}"
    )
    s = load_scenario(write(tmp_path, text, "paper.toml"))
    assert_same_scenario(s, load_scenario(PAPER))


def test_via_after_a_table_header_is_explained(tmp_path):
    text = without(VIA_TABLES).replace(
        'model = "puma560"', f'model = "puma560"\nvia = {paper.VIA_DEG.tolist()}'
    )
    with pytest.raises(
        ScenarioError, match=r"bad\.toml: via: missing required section \(found robot\.via"
    ):
        load_scenario(write(tmp_path, text))


def test_moveit_limits_equal_lists(tmp_path):
    tables = "".join(
        f"[limits.joints.joint{j + 1}]\nmax_velocity = {v}\nhas_acceleration_limits = true\n"
        f"max_acceleration = {a}\nmax_jerk = {k}\nmin_position = -180\nmax_position = 180\n"
        for j, (v, a, k) in enumerate(
            zip(paper.VELOCITY_DEG, paper.ACCELERATION_DEG, paper.JERK_DEG)
        )
    )
    text = without(LIMITS_TABLE).replace("[planner]", tables + "[planner]")
    s = load_scenario(write(tmp_path, text, "paper.toml"))
    assert_same_limits(s.limits, paper.limits())
    # Without position limits the PUMA560's own joint range applies, which the third via-point
    # leaves (-10 deg is inside, but the second's 100 deg on joint 3 is not: [-225, 45] deg).
    text = text.replace("min_position = -180\nmax_position = 180\n", "")
    with pytest.raises(ScenarioError, match=r"via\[1\]\.q\[2\]: 100 deg .* \[-225, 45\] deg"):
        load_scenario(write(tmp_path, text))


URDF = """<?xml version="1.0"?>
<robot name="planar2">
  <link name="base"/><link name="upper"/><link name="lower"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" effort="10" velocity="3"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="lower"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="3"/>
  </joint>
</robot>
"""

URDF_SCENARIO = """
via = [[0, 0], [45, -30], [90, 10]]
[scenario]
units = "deg"
[robot]
urdf = "robots/planar2.urdf"
[limits]
velocity = [90, 90]
acceleration = [180, 180]
jerk = [360, 360]
[planner.swarm]
size = 8
iterations = 4
repository = 8
[[obstacles]]
shape = "capsule"
radius = 0.05
length = 0.3
center = [0.3, -0.45, 0.0]
rpy = [1.5707963267948966, 0, 0]
[[links]]
name = "upper"
joint = "shoulder"
half_extents = [0.2, 0.03, 0.03]
placement_xyz = [0.2, 0, 0]
[[links]]
name = "lower"
joint = 1
half_extents = [0.15, 0.03, 0.03]
placement_xyz = [0.15, 0, 0]
placement_rpy = [0, 0, 0.1]
"""


def test_urdf_robot_relative_to_the_scenario_file(tmp_path, monkeypatch):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "planar2.urdf").write_text(URDF)
    (tmp_path / "cells").mkdir()
    path = write(tmp_path / "cells", URDF_SCENARIO.replace("robots/", "../robots/"), "cell.toml")
    monkeypatch.chdir(tmp_path / "robots")  # not the file's directory
    s = load_scenario(path)
    assert s.name == "cell" and s.robot.name == "planar2"
    assert s.joint_names == ("shoulder", "elbow")
    np.testing.assert_allclose(s.via, np.deg2rad([[0, 0], [45, -30], [90, 10]]), atol=1e-15)
    np.testing.assert_allclose(s.limits.position, [[-2.0, 2.0], [-2.5, 2.5]])
    np.testing.assert_allclose(s.limits.jerk, np.deg2rad([360, 360]))
    assert [b.joint for b in s.robot.links] == [0, 1]
    np.testing.assert_allclose(s.robot.links[1].placement[:3, :3], pin.rpy.rpyToMatrix(0, 0, 0.1))
    np.testing.assert_allclose(s.obstacles[0].rotation[:, 2], [0, -1, 0], atol=1e-15)
    result = hp.plan(s.via, s.obstacles, limits=s.limits, robot=s.robot, config=s.config)
    assert result.front.intervals.shape[1] == 4  # n + 1 intervals with free virtual points


def test_links_may_have_rounded_edges_and_a_urdf_its_geometry(tmp_path):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "planar2.urdf").write_text(URDF)
    rounded = URDF_SCENARIO.replace(
        "placement_rpy = [0, 0, 0.1]",
        "placement_rpy = [0, 0, 0.1]\nradius = 0.02\ncore = [0.13, 0.01, 0.01]",
    )
    links = load_scenario(write(tmp_path, rounded, "cell.toml")).robot.links
    assert links[0].core is None and links[1].radius == 0.02
    np.testing.assert_array_equal(links[1].core, [0.13, 0.01, 0.01])
    half = rounded.replace("core = [0.13, 0.01, 0.01]", "")
    with pytest.raises(ScenarioError, match=r"links\[1\]: rounded edges take both"):
        load_scenario(write(tmp_path, half, "half.toml"))
    wrong = URDF_SCENARIO.replace(
        'urdf = "robots/planar2.urdf"', 'urdf = "robots/planar2.urdf"\ngeometry = "hull"'
    )
    with pytest.raises(ScenarioError, match=r"robot\.geometry: expected one of 'boxes', 'rounded'"):
        load_scenario(write(tmp_path, wrong, "wrong.toml"))


def test_rpy_is_the_urdf_convention():
    # Hand-worked: a quarter turn of yaw maps x to y; of pitch, z to x; of roll, y to z; and the
    # URDF order applies roll first, then pitch, then yaw (R = Rz Ry Rx).
    q = np.pi / 2
    np.testing.assert_allclose(rpy_matrix((0, 0, q)) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(rpy_matrix((0, q, 0)) @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(rpy_matrix((q, 0, 0)) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    # Roll then yaw: y -> z (roll), and z is unmoved by yaw.
    np.testing.assert_allclose(rpy_matrix((q, 0, q)) @ [0, 1, 0], [0, 0, 1], atol=1e-15)


# --- every malformed file says where and why ----------------------------------------------------

BAD = {
    "missing section": (
        ("[limits]", "[limitz]"),
        r"bad\.toml: limitz: unknown key \(did you mean 'limits'\?\); allowed: scenario, robot",
    ),
    "missing limits": (
        ("velocity = [100, 95, 100, 150, 130, 110]", ""),
        "bad.toml: limits.velocity: missing required key",
    ),
    "unknown key": (
        ("velocity =", "velocty ="),
        r"bad\.toml: limits\.velocty: unknown key \(did you mean 'velocity'\?\); allowed: "
        "velocity, acceleration, jerk, position, joints",
    ),
    "unknown planner key": (
        ("seed = 0", "sead = 0"),
        r"bad\.toml: planner\.sead: unknown key .*allowed: swarm, seed, interval_bounds",
    ),
    "unknown swarm key": (
        ("size = 100", "particles = 100"),
        r"bad\.toml: planner\.swarm\.particles: unknown key; allowed: size, repository",
    ),
    "count per joint": (
        ("velocity = [100, 95, 100, 150, 130, 110]", "velocity = [100, 95, 100, 150, 130]"),
        r"bad\.toml: limits\.velocity: expected 6 numbers \(one per joint\), found 5",
    ),
    "via count": (
        ("q = [-10, 20, 15, 150, 30, 120]", "q = [-10, 20, 15]"),
        r"bad\.toml: via\[0\]\.q: expected 6 numbers \(one per joint\), found 3",
    ),
    "non-numeric": (
        ("jerk = [60, 66,", 'jerk = [60, "fast",'),
        r"bad\.toml: limits\.jerk\[1\]: expected a positive number, found string 'fast'",
    ),
    "negative limit": (
        ("jerk = [60, 66,", "jerk = [60, -66,"),
        r"bad\.toml: limits\.jerk\[1\]: expected a positive number, found -66",
    ),
    "bad unit": (
        ('units = "deg"', 'units = "degrees"'),
        r"bad\.toml: scenario\.units: expected one of 'deg', 'rad', found string 'degrees'",
    ),
    "missing unit": (
        ('units = "deg"', ""),
        r"bad\.toml: scenario\.units: missing required key",
    ),
    "via outside position limits": (
        ("q = [20, 120, -10, 40, 90, 100]", "q = [20, 190, -10, 40, 90, 100]"),
        r"bad\.toml: via\[2\]\.q\[1\]: 190 deg is outside the position limits \[-180, 180\] deg "
        "of joint 'joint2'",
    ),
    "position order": (
        ("position = [180, 180, 180, 180, 180, 180]", f"position = {[[10, -10]] + [[-9, 9]] * 5}"),
        r"bad\.toml: limits\.position\[0\]: expected lower < upper, found \[10, -10\]",
    ),
    "bad refine": (
        ('refine = "all"', 'refine = "everything"'),
        r"bad\.toml: planner\.refine: expected one of 'none', 'selected', 'all', found string "
        "'everything'",
    ),
    "swarm validation": (
        ("size = 100", "size = 0"),
        r"bad\.toml: planner\.swarm: swarm\.size must be an integer in 1\.\.5000, got 0",
    ),
    "swarm type": (
        ("size = 100", "size = 100.0"),
        r"bad\.toml: planner\.swarm\.size: expected an integer, found number 100\.0",
    ),
    "interval bounds": (
        ("interval_bounds = [0.05, 5.0]", "interval_bounds = [5.0, 0.05]"),
        r"bad\.toml: planner: interval_bounds must satisfy 0 < low < high",
    ),
    "bad selection": (
        ("interval_bounds = [0.05, 5.0]", 'interval_bounds = [0.05, 5.0]\nselect = "slowest"'),
        r"bad\.toml: planner\.select: selection 'slowest': expected 'knee', 'fastest'",
    ),
    "selection type": (
        ("interval_bounds = [0.05, 5.0]", "interval_bounds = [0.05, 5.0]\nselect = 3"),
        r"bad\.toml: planner\.select: expected a non-empty string, found",
    ),
    "unknown robot": (
        ('model = "puma560"', 'model = "kuka"'),
        r"bad\.toml: robot\.model: expected one of 'puma560', 'panda', .*'z1', found string 'kuka'",
    ),
    "missing urdf": (
        ('model = "puma560"', 'urdf = "nowhere.urdf"'),
        r"bad\.toml: robot\.urdf: file not found: .*nowhere\.urdf",
    ),
    "syntax error": (
        ("seed = 0", "seed = = 0"),
        r"bad\.toml: invalid TOML: .*line",
    ),
}

OBSTACLE = '\n[[obstacles]]\nshape = "sphere"\nradius = 0.06\ncenter = [0.5, 0.5, 0.5]\n'
BAD_OBSTACLES = {
    "bad shape name": (
        ('shape = "sphere"', 'shape = "ball"'),
        r"bad\.toml: obstacles\[0\]\.shape: expected one of 'sphere', 'box', 'cylinder', "
        "'capsule', found string 'ball'",
    ),
    "negative radius": (
        ("radius = 0.06", "radius = -0.06"),
        r"bad\.toml: obstacles\[0\]\.radius: expected a positive number \(metres\), found -0\.06",
    ),
    "key of another shape": (
        ("radius = 0.06", "size = [0.1, 0.1, 0.1]"),
        r"bad\.toml: obstacles\[0\]\.size: unknown key; allowed: shape, radius, center",
    ),
    "center count": (
        ("center = [0.5, 0.5, 0.5]", "center = [0.5, 0.5]"),
        r"bad\.toml: obstacles\[0\]\.center: expected 3 numbers \(x, y, z\) in metres, found 2",
    ),
    "bad rotation": (
        ('shape = "sphere"\nradius = 0.06', 'shape = "box"\nsize = [0.1, 0.1, 0.1]\nrpy = [0, 0]'),
        r"bad\.toml: obstacles\[0\]\.rpy: expected 3 numbers \(roll, pitch, yaw\) in rad, found 2",
    ),
}


def test_planner_select_reads_a_rule(tmp_path):
    old = "[planner]\n"
    text = paper_text(old, old + 'select = "jerk <= 1.5"\n')
    assert text != paper_text()
    config = load_scenario(write(tmp_path, text)).config
    assert config.selection == hp.Selection(hp.SelectRule.JERK, 1.5)
    assert load_scenario(write(tmp_path, paper_text())).config.selection == hp.Selection()


@pytest.mark.parametrize("case", list(BAD))
def test_invalid_files_name_file_and_key(tmp_path, case):
    (old, new), message = BAD[case]
    with pytest.raises(ScenarioError, match=message):
        load_scenario(write(tmp_path, paper_text(old, new)))


@pytest.mark.parametrize("case", list(BAD_OBSTACLES))
def test_invalid_obstacles_name_file_and_key(tmp_path, case):
    (old, new), message = BAD_OBSTACLES[case]
    text = paper_text() + OBSTACLE.replace(old, new)
    with pytest.raises(ScenarioError, match=message):
        load_scenario(write(tmp_path, text))


def test_invalid_moveit_limits(tmp_path):
    base = without(LIMITS_TABLE)
    joint = "[limits.joints.joint{j}]\nmax_velocity = 1\nmax_acceleration = 2\nmax_jerk = 3\n"
    five = "".join(joint.format(j=j) for j in range(1, 6))
    with pytest.raises(ScenarioError, match=r"bad\.toml: limits\.joints\.joint6: missing required"):
        load_scenario(write(tmp_path, base + five))
    extra = five + joint.format(j=6) + joint.format(j=7)
    with pytest.raises(
        ScenarioError, match=r"limits\.joints\.joint7: unknown key .*; allowed: joint1"
    ):
        load_scenario(write(tmp_path, base + extra))
    off = five + joint.format(j=6).replace("max_jerk = 3", "has_jerk_limits = false")
    with pytest.raises(ScenarioError, match=r"joint6\.has_jerk_limits: hybridplan needs a jerk"):
        load_scenario(write(tmp_path, base + off))


def test_urdf_robot_with_obstacles_needs_links(tmp_path):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "planar2.urdf").write_text(URDF)
    text = URDF_SCENARIO.split("[[links]]")[0]
    # By default the link boxes come from the URDF's collision elements: this one has none.
    with pytest.raises(
        ScenarioError, match=r"bad\.toml: links: the robot 'planar2' carries no link boxes"
    ):
        load_scenario(write(tmp_path, text))
    # Without obstacles it plans kinematically.
    free = load_scenario(write(tmp_path, text.split("[[obstacles]]")[0]))
    assert free.robot.links == () and not free.obstacles
    without = text.replace("[robot]\n", "[robot]\ncollision = false\n")
    assert without != text
    with pytest.raises(
        ScenarioError, match=r"bad\.toml: links: the robot 'planar2' carries no link boxes"
    ):
        load_scenario(write(tmp_path, without))
    bad_joint = URDF_SCENARIO.replace('joint = "shoulder"', 'joint = "hip"')
    with pytest.raises(
        ScenarioError, match=r"bad\.toml: links\[0\]\.joint: expected a joint index"
    ):
        load_scenario(write(tmp_path, bad_joint))


def test_scenario_error_is_an_invalid_input():
    assert issubclass(ScenarioError, hp.InvalidInput) and issubclass(ScenarioError, ValueError)
    with pytest.raises(ScenarioError, match=r"<scenario>: scenario: missing required section"):
        parse_scenario({})


def test_config_replace_keeps_working():
    # The Scenario is frozen; settings are changed by building a new config.
    s = load_scenario(PAPER)
    assert replace(s.config, swarm=TINY).swarm == TINY


def test_the_documented_example_file_parses():
    page = (DOCS / "scenarios.md").read_text()
    example = re.findall(r"```toml\n(.*?)```", page, re.DOTALL)[0]
    s = parse_scenario(tomllib.loads(example), Path("cell.toml"))
    assert s.name == "cell" and len(s.obstacles) == 3 and len(s.robot.links) == 1
    np.testing.assert_allclose(s.obstacles[1].rotation, rpy_matrix((0, 0, 0.5)))
    assert s.config.refine == "selected" and s.config.margin == 0.01


# --- files that cannot be read as a scenario ---------------------------------------------------


@pytest.mark.parametrize(
    ("content", "pattern"),
    [
        (b'[scenario]\nname = "caf\xe9"\n', r"not UTF-8 text \(byte 0xe9 at offset 22\)"),
        (b"a = " + b"[" * 3000 + b"]" * 3000 + b"\n", r"nested too deeply"),
        (b"a = " + b"{b = " * 3000 + b"1" + b"}" * 3000 + b"\n", r"nested too deeply"),
        (b"\x00\x01\x02", r"invalid TOML"),
    ],
)
def test_unreadable_files_are_scenario_errors_naming_the_file(tmp_path, content, pattern):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(ScenarioError, match=rf"^{re.escape(str(path))}: .*{pattern}"):
        load_scenario(path)


def test_only_regular_files_of_bounded_size_are_read(tmp_path):
    if Path("/dev/zero").exists():  # a device: read without end before this check
        with pytest.raises(ScenarioError, match=r"/dev/zero: not a regular file"):
            load_scenario("/dev/zero")
    with pytest.raises(ScenarioError, match="not a regular file"):
        load_scenario(tmp_path)  # a folder
    big = tmp_path / "big.toml"
    with big.open("wb") as f:
        f.write(b"# " + b"x" * (MAX_SCENARIO_BYTES - 1) + b"\n")
    with pytest.raises(ScenarioError, match=r"big\.toml: larger than 16 MiB"):
        load_scenario(big)
