"""Export: ROS-style JointTrajectory dicts, sample tables and CSV, strict JSON of a PlanResult."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest

import hybridplan as hp
import hybridplan.paper
from hybridplan.io.export import (
    joint_trajectory,
    result_dict,
    samples_table,
    write_csv,
    write_result_json,
)

TINY = hp.PlannerConfig(swarm=hp.SwarmConfig(size=20, iterations=5, repository=20))
NAMES = hp.puma560().joint_names


@pytest.fixture(scope="module")
def result(paper_swarm):
    return paper_swarm


@pytest.fixture(scope="module")
def refined():
    config = dataclasses.replace(TINY, refine="selected")
    return hp.plan(hybridplan.paper.via(), limits=hybridplan.paper.limits(), config=config)


def _seconds(point):
    stamp = point["time_from_start"]
    return stamp["sec"] + stamp["nanosec"] * 1e-9


def _only_json_types(value):
    if isinstance(value, dict):
        return all(isinstance(k, str) and _only_json_types(v) for k, v in value.items())
    if isinstance(value, list):
        return all(_only_json_types(v) for v in value)
    if isinstance(value, float):
        return math.isfinite(value)
    return value is None or type(value) in (bool, int, str)


# joint_trajectory ------------------------------------------------------------------------------


def test_joint_trajectory_points_are_the_spline_at_their_stamps(result):
    traj = result.trajectory
    msg = joint_trajectory(traj, NAMES, dt=0.01)
    assert msg["joint_names"] == list(NAMES)
    t = np.minimum([_seconds(p) for p in msg["points"]], traj.duration)
    for key, nu in (("positions", 0), ("velocities", 1), ("accelerations", 2)):
        values = np.array([p[key] for p in msg["points"]])
        np.testing.assert_allclose(values, traj(t, nu), rtol=0, atol=1e-12)
    assert all(p["effort"] == [] for p in msg["points"])


def test_joint_trajectory_times_span_the_motion_at_dt(result):
    traj = result.trajectory
    msg = joint_trajectory(traj, NAMES, dt=0.01)
    stamps = [p["time_from_start"] for p in msg["points"]]
    assert all(type(s["sec"]) is int and type(s["nanosec"]) is int for s in stamps)
    assert all(0 <= s["nanosec"] < 1_000_000_000 for s in stamps)
    t = np.array([_seconds(p) for p in msg["points"]])
    assert t[0] == 0.0
    assert np.all(np.diff(t) > 0)
    assert 0 <= traj.duration - t[-1] <= 1e-9  # the end, to the message's resolution
    np.testing.assert_allclose(np.diff(t)[:-1], 0.01, atol=1e-9)
    assert 0 < t[-1] - t[-2] <= 0.01 + 1e-9
    assert len(t) == math.ceil(traj.duration / 0.01 - 1e-6) + 1


def test_joint_trajectory_meets_the_boundary_conditions(result):
    msg = joint_trajectory(result.trajectory, NAMES, dt=0.05)
    via = hybridplan.paper.via()
    for point, q in ((msg["points"][0], via[0]), (msg["points"][-1], via[-1])):
        np.testing.assert_allclose(point["positions"], q, atol=1e-9)
        np.testing.assert_allclose(point["velocities"], 0.0, atol=1e-9)
        np.testing.assert_allclose(point["accelerations"], 0.0, atol=1e-9)


def test_joint_trajectory_json_round_trip(result):
    msg = joint_trajectory(result.trajectory, NAMES, dt=0.1)
    assert json.loads(json.dumps(msg, allow_nan=False)) == msg


def test_joint_trajectory_grid_landing_on_the_end_gives_no_duplicate():
    via = np.deg2rad([[0.0, 10.0], [30.0, -20.0], [60.0, 5.0]])
    traj = hp.ViaPointSpline(via, [0.125, 0.375, 0.375, 0.125])  # duration 1 s exactly
    msg = joint_trajectory(traj, ["a", "b"], dt=0.25)
    assert [_seconds(p) for p in msg["points"]] == [0.0, 0.25, 0.5, 0.75, 1.0]
    longer = joint_trajectory(traj, ["a", "b"], dt=5.0)  # dt beyond the duration: both ends
    assert [_seconds(p) for p in longer["points"]] == [0.0, 1.0]


# samples_table and write_csv -------------------------------------------------------------------


@pytest.mark.parametrize("rate", [1000.0, 37.0])
def test_samples_table_is_the_spline_on_a_uniform_grid(result, rate):
    traj = result.trajectory
    header, rows = samples_table(traj, rate_hz=rate, joint_names=NAMES)
    dof = traj.dof
    assert header == ["t"] + [f"{p}_{n}" for p in ("q", "qd", "qdd", "qddd") for n in NAMES]
    assert rows.shape[1] == 1 + 4 * dof
    assert rows.shape[0] in (
        math.floor(traj.duration * rate) + 1,
        math.floor(traj.duration * rate) + 2,
    )
    t = rows[:, 0]
    assert t[0] == 0.0 and t[-1] == traj.duration
    np.testing.assert_allclose(np.diff(t)[:-1], 1.0 / rate, rtol=1e-9)
    assert 0 < t[-1] - t[-2] <= 1.0 / rate * (1 + 1e-9)
    for nu in range(4):
        np.testing.assert_array_equal(rows[:, 1 + nu * dof : 1 + (nu + 1) * dof], traj(t, nu))


def test_samples_table_in_degrees_converts_every_angle(result):
    header_rad, rad = samples_table(result.trajectory, rate_hz=200.0)
    header_deg, deg = samples_table(result.trajectory, rate_hz=200.0, units="deg")
    assert header_deg == header_rad
    assert header_rad[1] == "q_joint1"  # default names joint1..joint<dof>
    np.testing.assert_array_equal(deg[:, 0], rad[:, 0])  # time stays in seconds
    np.testing.assert_array_equal(deg[:, 1:], np.rad2deg(rad[:, 1:]))


@pytest.mark.parametrize("units", ["rad", "deg"])
def test_write_csv_reads_back_as_the_table(result, tmp_path, units):
    path = write_csv(tmp_path / "traj.csv", result.trajectory, 250.0, units, NAMES)
    assert path.exists()
    header, rows = samples_table(result.trajectory, 250.0, units, NAMES)
    np.testing.assert_array_equal(np.loadtxt(path, delimiter=",", skiprows=1), rows)
    with path.open(newline="") as f:
        lines = list(csv.reader(f))
    assert [h.split(" [")[0] for h in lines[0]] == header
    assert lines[0][0] == "t [s]"
    assert f"q_{NAMES[0]} [{units}]" in lines[0]
    assert f"qddd_{NAMES[-1]} [{units}/s^3]" in lines[0]
    np.testing.assert_array_equal(np.array(lines[1:], dtype=float), rows)


# result_dict and write_result_json -------------------------------------------------------------


def test_result_dict_is_strict_json_of_the_result(result):
    data = result_dict(result, NAMES)
    assert _only_json_types(data)
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    assert data["selected"] == result.selected
    assert data["success"] is result.success and data["message"] == result.message
    assert data["seed"] == result.seed and data["evaluations"] == result.evaluations
    np.testing.assert_array_equal(data["front"]["objectives"], result.front.objectives)
    np.testing.assert_array_equal(data["front"]["intervals"], result.front.intervals)
    np.testing.assert_array_equal(data["front"]["violation"], result.front.violation)
    assert len(data["front"]["membership"]) == len(result.front)
    assert data["front"]["clearance"] == [None] * len(result.front)  # inf without obstacles
    assert data["clearance"] is None
    fields = {f.name for f in dataclasses.fields(hp.Metrics)}
    assert set(data["metrics"]) == fields
    assert data["metrics"]["min_time"] == result.metrics.min_time
    assert data["timings"] == result.timings
    assert data["trajectory"]["joint_names"] == list(NAMES)
    assert data["trajectory"]["duration"] == result.trajectory.duration
    assert data["refinements"] == [] and data["swarm_front"] is None
    versions = data["versions"]
    assert set(versions) == {"hybridplan", "numpy", "scipy", "casadi", "pinocchio", "coal"}
    assert versions["hybridplan"] == hp.__version__
    assert versions["numpy"] == np.__version__
    assert all(isinstance(v, str) for v in versions.values())  # all are dependencies


def test_result_dict_carries_the_inputs_and_the_status():
    via, limits = hybridplan.paper.via(), hybridplan.paper.limits()
    far = [
        hp.Sphere(0.1, [2.0, 2.0, 2.0]),
        hp.Union([hp.Box([0.1, 0.2, 0.3], [3.0, 0.0, 0.0]), hp.Capsule(0.05, 0.4, [0, 3, 0])]),
    ]
    ends = hp.BoundaryConditions(end_velocity=[0.01] * 6)
    result = hp.plan(via, far, limits=limits, config=TINY, boundary=ends)
    data = json.loads(json.dumps(result_dict(result), allow_nan=False))
    assert data["status"] == "ok" and data["success"] is True
    inputs = data["inputs"]
    assert inputs["units"] == {"angle": "rad", "length": "m", "time": "s"}
    assert inputs["robot"] == "puma560" and inputs["joint_names"] == list(NAMES)
    assert inputs["joint_kinds"] == ["revolute"] * 6
    np.testing.assert_array_equal(inputs["via"], via)
    for key in ("velocity", "acceleration", "jerk", "position"):
        np.testing.assert_array_equal(inputs["limits"][key], getattr(limits, key))
    assert inputs["limits"]["position_from_robot"] is False
    assert inputs["boundary"]["end_velocity"] == [0.01] * 6
    assert inputs["boundary"]["start_jerk"] == [0.0] * 6
    sphere, union = inputs["obstacles"]
    assert sphere == {"shape": "sphere", "radius": 0.1, "center": [2.0, 2.0, 2.0]}
    assert union["shape"] == "union" and [p["shape"] for p in union["parts"]] == ["box", "capsule"]
    assert union["parts"][0]["size"] == [0.1, 0.2, 0.3]
    assert union["parts"][1]["length"] == 0.4 and union["parts"][1]["center"] == [0, 3, 0]
    assert [b["name"] for b in inputs["links"]] == [b.name for b in hp.puma560().links]
    wrist = hp.puma560().links[-1]
    assert inputs["links"][-1]["joint"] == wrist.joint
    np.testing.assert_array_equal(inputs["links"][-1]["placement"], wrist.placement)
    # The recorded inputs plan the same front again.
    again = hp.plan(
        np.array(inputs["via"]),
        [hp.Sphere(o["radius"], o["center"]) for o in inputs["obstacles"][:1]] + far[1:],
        limits=hp.Limits(**{k: inputs["limits"][k] for k in ("velocity", "acceleration", "jerk")},
                         position=np.array(inputs["limits"]["position"])),
        config=TINY,
        boundary=hp.BoundaryConditions(end_velocity=inputs["boundary"]["end_velocity"]),
    )  # fmt: skip
    np.testing.assert_array_equal(again.front.intervals, result.front.intervals)


def test_result_dict_carries_the_diagnosis_of_a_failing_plan(result):
    via, obstacles = hybridplan.paper.blocked_scene("near-via")
    config = dataclasses.replace(TINY, swarm=hp.SwarmConfig(size=20, iterations=25, repository=20))
    failed = hp.plan(via, obstacles, limits=hybridplan.paper.limits(), config=config)
    data = json.loads(json.dumps(result_dict(failed), allow_nan=False))
    d = failed.diagnosis
    assert data["status"] == "colliding" and data["diagnosis"]["gave_up"] is True
    assert data["diagnosis"]["iterations"] == d.iterations == 5  # 20 % of 25
    assert data["diagnosis"]["advice"] == [a.name for a in d.advice]
    assert "SHAPE_FREEDOM" in data["diagnosis"]["advice"]
    assert data["diagnosis"]["advice_text"][0] in failed.message
    assert data["diagnosis"]["link"] == d.link and data["diagnosis"]["nearest_via"] == d.nearest_via
    assert result_dict(result)["diagnosis"] is None  # a plan that succeeded


def test_result_dict_carries_the_refinements(refined):
    assert refined.refinements  # the plan refined its selected member
    data = result_dict(refined)
    json.dumps(data, allow_nan=False)
    assert len(data["refinements"]) == len(refined.refinements)
    for record, ref in zip(data["refinements"], refined.refinements):
        for key in (
            "accepted",
            "minimised",
            "status",
            "iterations",
            "rounds",
            "message",
            "seconds",
        ):
            assert record[key] == getattr(ref, key)
        for key in ("kind", "reason", "outcome"):  # enumerations as their values
            assert record[key] == getattr(ref, key).value
        np.testing.assert_array_equal(record["before"], ref.before)
        np.testing.assert_array_equal(record["after"], ref.after)
    np.testing.assert_array_equal(data["swarm_front"]["objectives"], refined.swarm_front.objectives)
    assert data["config"]["refine"] == "selected"


def test_write_result_json_reads_back(result, tmp_path):
    path = write_result_json(tmp_path / "plan.json", result, NAMES)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == result_dict(result, NAMES)


# bad inputs ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call, expected",
    [
        (lambda t: joint_trajectory(t, NAMES, dt=0.0), "dt must be a positive"),
        (lambda t: joint_trajectory(t, NAMES, dt=-0.01), "got -0.01"),
        (lambda t: joint_trajectory(t, NAMES, dt=float("nan")), "dt must be a positive"),
        (lambda t: joint_trajectory(t, NAMES[:5]), "has 5 names but the trajectory has 6 joints"),
        (lambda t: joint_trajectory(t, ["a"] * 6), "unique"),
        (lambda t: joint_trajectory(t, "joint1"), "single string"),
        (
            lambda t: samples_table(t, units="grad"),
            "one of ('rad', 'deg'), got 'grad'",
        ),
        (lambda t: samples_table(t, rate_hz=0), "rate_hz must be a positive"),
        (
            lambda t: samples_table(t, joint_names=["a", "b"]),
            "2 names but the trajectory has 6",
        ),
    ],
)
def test_bad_inputs_say_expected_and_got(result, call, expected):
    with pytest.raises(hp.InvalidInput) as info:
        call(result.trajectory)
    assert expected in str(info.value)


def test_result_dict_checks_the_names(result, tmp_path):
    with pytest.raises(hp.InvalidInput, match="has 7 names but the trajectory has 6 joints"):
        result_dict(result, [*NAMES, "extra"])
    with pytest.raises(hp.InvalidInput, match="units must be one of"):
        write_csv(tmp_path / "x.csv", result.trajectory, units="turns")
    assert not (tmp_path / "x.csv").exists()


def test_row_and_point_limits_allow_exactly_what_is_written(result, tmp_path):
    trajectory = result.trajectory
    _, table = samples_table(trajectory, rate_hz=50.0)
    rows = len(table)
    # Every 20 ms from 0, and the end time unless it is on the grid.
    assert rows - math.floor(trajectory.duration * 50.0) in (1, 2)
    points = len(joint_trajectory(trajectory, NAMES, dt=0.02)["points"])
    # Within the limit: the same outputs; one fewer allowed: refused, nothing written.
    samples_table(trajectory, rate_hz=50.0, max_rows=rows)
    joint_trajectory(trajectory, NAMES, dt=0.02, max_points=points)
    with pytest.raises(hp.InvalidInput, match=f"more than max_rows = {rows - 1:,}"):
        samples_table(trajectory, rate_hz=50.0, max_rows=rows - 1)
    with pytest.raises(hp.InvalidInput, match=f"more than max_points = {points - 1:,}"):
        joint_trajectory(trajectory, NAMES, dt=0.02, max_points=points - 1)
    with pytest.raises(hp.InvalidInput, match="more than max_rows"):
        write_csv(tmp_path / "big.csv", trajectory, rate_hz=1e12)  # refused before sampling
    assert not (tmp_path / "big.csv").exists()
    with pytest.raises(hp.InvalidInput, match="more than max_samples"):
        trajectory.sample(1e-12)
