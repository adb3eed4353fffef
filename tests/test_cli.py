"""The ``hybridplan`` command end to end, on scenario files with a tiny swarm.

Most runs call :func:`hybridplan.cli.main` in-process; one goes through ``python -m
hybridplan.cli`` and one through the installed console script. The outputs are checked against
independent computations: the CSV against the spline rebuilt from result.json (and against a
re-plan through the API), its grid against the rate, PNGs by their signature; ``plan-many``'s
against ``plan`` on the same file, and its local pool against a Dask cluster.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
from conftest import SCENARIOS

import hybridplan as hp
from hybridplan import paper
from hybridplan.cli import folder_names, main, single
from hybridplan.cli import many as cli_many
from hybridplan.execution import many
from hybridplan.io import export
from hybridplan.io.scenario import load_scenario

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
RATE = 100.0  # Hz: a coarse grid keeps the CSV small
OUTPUTS = ("result.json", "trajectory.csv", "joint_trajectory.json", "front.png", "joints.png")

VIA_DEG = [
    [-10, 20, 15, 150, 30, 120],
    [60, 50, 100, 100, 110, 60],
    [20, 120, -10, 40, 90, 100],
    [55, 35, 30, 10, 70, 25],
]
LIMITS_DEG = {
    "velocity": [100, 95, 100, 150, 130, 110],
    "acceleration": [60, 60, 75, 70, 90, 80],
    "jerk": [60, 66, 85, 70, 75, 70],
    "position": [180] * 6,
}


def _toml_list(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def scenario_text(
    name: str,
    units: str = "deg",
    refine: str = "none",
    interval_bounds: tuple[float, float] = (0.05, 5.0),
    sphere: bool = False,
) -> str:
    """A scenario file following docs/scenarios.md: the paper's via-points and limits (in
    ``units``), a swarm of 10 for 3 iterations, optionally scene (a)'s sphere."""
    convert = np.deg2rad if units == "rad" else np.asarray
    lines = [
        "[scenario]",
        f'name = "{name}"',
        f'units = "{units}"',
        "",
        "[robot]",
        'model = "puma560"',
        "",
    ]
    for q in VIA_DEG:
        lines += ["[[via]]", f"q = {_toml_list(convert(q))}"]
    lines += ["", "[limits]"]
    lines += [f"{key} = {_toml_list(convert(v))}" for key, v in LIMITS_DEG.items()]
    lines += [
        "",
        "[planner]",
        "seed = 0",
        f"interval_bounds = {_toml_list(interval_bounds)}",
        f'refine = "{refine}"',
        "",
        "[planner.swarm]",
        "size = 10",
        "iterations = 3",
        "repository = 10",
    ]
    if sphere:  # scene (a), examples/scenarios/scene_a.toml
        lines += [
            "",
            "[[obstacles]]",
            'shape = "sphere"',
            "radius = 0.06",
            "center = [-0.226, -0.362, -0.019]",
        ]
    return "\n".join(lines) + "\n"


@dataclass
class Run:
    code: int
    out: Path
    stdout: str
    stderr: str

    def result(self) -> dict:
        return json.loads((self.out / "result.json").read_text())


def run_main(*args: str) -> Run:
    """``main(args)`` with stdout and stderr captured (not terminals, so tqdm stays quiet)."""
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(list(args))
    out = Path(args[args.index("--out") + 1])
    return Run(code, out, stdout.getvalue(), stderr.getvalue())


@pytest.fixture(scope="module")
def scenes(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("scenes")
    texts = {
        "deg": scenario_text("small_deg", refine="selected"),
        "rad": scenario_text("small_rad", units="rad"),
        "none": scenario_text("small_none"),
        "sphere": scenario_text("small_sphere", sphere=True),
        # Every interval at most 0.1 s: four via-points tens of degrees apart cannot be reached
        # within Table IV's limits in under 0.5 s, whatever the swarm does.
        "infeasible": scenario_text("too_fast", interval_bounds=(0.05, 0.1)),
    }
    paths = {}
    for key, text in texts.items():
        paths[key] = root / f"{key}.toml"
        paths[key].write_text(text)
    return paths


@pytest.fixture(scope="module")
def planned(scenes, tmp_path_factory) -> Run:
    """The degree scenario with refinement of the selected member, default options."""
    out = tmp_path_factory.mktemp("planned") / "out"
    return run_main("plan", str(scenes["deg"]), "--out", str(out), "--rate", str(RATE))


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as f:
        header = next(csv.reader(f))
    return header, np.loadtxt(path, delimiter=",", skiprows=1)


def expected_times(duration: float, rate: float) -> np.ndarray:
    """Every ``k / rate`` up to ``duration``, then ``duration`` itself if it is off the grid."""
    steps = math.floor(duration * rate + 1e-9)
    t = np.arange(steps + 1) / rate
    return t if duration - t[-1] <= 1e-9 * max(1.0, duration) else np.append(t, duration)


def spline_from_json(data: dict) -> hp.ViaPointSpline:
    traj = data["trajectory"]
    return hp.ViaPointSpline(traj["via"], traj["intervals"], traj["mode"])


def assert_png(path: Path) -> None:
    assert path.read_bytes()[:8] == PNG_SIGNATURE, path


# --- a successful plan ---------------------------------------------------------------------


def test_plan_writes_the_outputs(planned):
    assert planned.code == 0, planned.stderr
    assert planned.stderr == ""
    for name in OUTPUTS:
        assert (planned.out / name).is_file(), name
    assert not (planned.out / "clearance.png").exists()  # no obstacles
    assert not (planned.out / "scene.png").exists()
    for name in ("front.png", "joints.png"):
        assert_png(planned.out / name)
    data = planned.result()
    for key in ("selected", "front", "metrics", "versions"):
        assert key in data
    assert data["success"] is True
    assert 0 <= data["selected"] < len(data["front"]["objectives"])
    assert data["versions"]["hybridplan"] == hp.__version__
    assert len(data["refinements"]) == 1  # refine = "selected" in the file


def test_joint_trajectory_json_is_the_ros_layout_of_the_plan(planned, scenes, tmp_path):
    message = json.loads((planned.out / "joint_trajectory.json").read_text())
    data = planned.result()
    assert message["joint_names"] == data["trajectory"]["joint_names"]
    points = message["points"]
    t = np.array(
        [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in points]
    )
    q = np.array([p["positions"] for p in points])
    qd = np.array([p["velocities"] for p in points])
    # Every 1 / RATE s from 0, the last at the duration (to the nanosecond); SI and radians.
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    np.testing.assert_allclose(np.diff(t)[:-1], 1.0 / RATE, atol=1e-9)
    T = np.array(data["front"]["objectives"])[data["selected"], 0]
    assert t[-1] == pytest.approx(T, abs=1e-9)
    via = np.deg2rad(VIA_DEG)
    np.testing.assert_allclose(q[0], via[0], atol=1e-12)
    np.testing.assert_allclose(q[-1], via[-1], atol=1e-7)
    # The velocities are the positions' rate: central differences agree.
    central = (q[2:] - q[:-2]) / (t[2:] - t[:-2])[:, None]
    scale = np.abs(qd).max()
    np.testing.assert_allclose(central, qd[1:-1], atol=2e-3 * scale)
    # ROS 1's duration fields on request.
    args = ["plan", str(scenes["none"]), "--out", str(tmp_path), "--rate", "10", "--quiet"]
    run = run_main(*args, "--ros1", "--no-figures")
    assert run.code == 0, run.stderr
    first = json.loads((tmp_path / "joint_trajectory.json").read_text())["points"][-1]
    assert set(first["time_from_start"]) == {"secs", "nsecs"}


def test_summary_names_the_scenario_and_the_files(planned):
    assert "small_deg" in planned.stdout
    for name in OUTPUTS:
        assert f"wrote {planned.out / name}" in planned.stdout


def test_csv_is_sampled_at_the_rate_in_degrees(planned):
    data = planned.result()
    header, rows = read_csv(planned.out / "trajectory.csv")
    duration = data["trajectory"]["duration"]
    assert header[0] == "t [s]"
    assert header[1] == "q_joint1 [deg]" and header[-1] == "qddd_joint6 [deg/s^3]"
    assert rows.shape == (len(expected_times(duration, RATE)), 1 + 4 * 6)
    t = rows[:, 0]
    assert t[0] == 0.0 and t[-1] == pytest.approx(duration, abs=1e-12)
    assert np.allclose(np.diff(t[:-1]), 1.0 / RATE, rtol=0, atol=1e-12)
    assert 0 < t[-1] - t[-2] <= 1.0 / RATE + 1e-12
    spline = spline_from_json(data)
    for nu in range(4):
        block = rows[:, 1 + 6 * nu : 1 + 6 * (nu + 1)]
        assert np.allclose(block, np.rad2deg(spline(t, nu)), rtol=1e-12, atol=1e-9), nu
    # The motion starts and ends at the file's via-points, given in degrees.
    assert np.allclose(rows[0, 1:7], VIA_DEG[0]) and np.allclose(rows[-1, 1:7], VIA_DEG[-1])


def test_csv_of_a_radian_file_is_in_radians(scenes, tmp_path):
    args = ["plan", str(scenes["rad"]), "--out", str(tmp_path), "--rate", "20", "--quiet"]
    run = run_main(*args, "--no-figures")
    assert run.code == 0, run.stderr
    header, rows = read_csv(tmp_path / "trajectory.csv")
    assert header[1] == "q_joint1 [rad]"
    spline = spline_from_json(run.result())
    assert np.allclose(rows[:, 1:7], spline(rows[:, 0]), rtol=1e-12, atol=1e-12)
    assert np.allclose(np.diff(rows[:-1, 0]), 1 / 20.0, rtol=0, atol=1e-12)


def test_quiet_prints_nothing(scenes, tmp_path):
    args = ["plan", str(scenes["none"]), "--out", str(tmp_path), "--rate", "20", "--quiet"]
    run = run_main(*args, "--no-figures")
    assert run.code == 0, run.stderr
    assert run.stdout == ""
    assert (tmp_path / "result.json").is_file()


def test_no_figures_writes_the_data_files_only(scenes, tmp_path):
    args = ["plan", str(scenes["sphere"]), "--out", str(tmp_path), "--rate", "20"]
    run = run_main(*args, "--no-figures")
    assert run.code == 0, run.stderr
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == ["joint_trajectory.json", "result.json", "trajectory.csv"]
    assert "png" not in run.stdout  # the summary lists what was written


def test_seed_overrides_the_file_deterministically(scenes, tmp_path):
    def objectives(seed: int, where: str) -> np.ndarray:
        out = tmp_path / where
        args = ["plan", str(scenes["none"]), "--out", str(out), "--rate", "10", "--quiet"]
        run = run_main(*args, "--seed", str(seed), "--no-figures")
        assert run.code == 0, run.stderr
        data = run.result()
        assert data["seed"] == seed
        return np.array(data["front"]["objectives"])

    first, again, other = objectives(3, "a"), objectives(3, "b"), objectives(4, "c")
    assert np.array_equal(first, again)
    assert first.shape != other.shape or not np.array_equal(first, other)
    # The same plan through the API, from the same file with the same seed.
    s = load_scenario(scenes["none"])
    config = replace(s.config, seed=3)
    result = hp.plan(s.via, s.obstacles, limits=s.limits, robot=s.robot, config=config)
    assert np.allclose(result.front.objectives, first, rtol=1e-12, atol=0)


def test_no_refine_skips_the_refinement(scenes, tmp_path):
    args = ["plan", str(scenes["deg"]), "--out", str(tmp_path), "--rate", "10", "--quiet"]
    run = run_main(*args, "--no-refine", "--no-figures")
    assert run.code == 0, run.stderr
    data = run.result()
    assert data["refinements"] == []
    assert data["swarm_front"] is None and data["swarm_metrics"] is None
    assert data["timings"]["refinement"] == 0.0


def test_obstacles_add_the_clearance_plot(scenes, tmp_path):
    run = run_main("plan", str(scenes["sphere"]), "--out", str(tmp_path), "--rate", "10", "--quiet")
    assert run.code == 0, run.stderr
    for name in ("front.png", "joints.png", "clearance.png", "scene.png"):
        assert_png(tmp_path / name)
    data = run.result()
    # margin 0: the selected member's certified clearance is a finite non-negative distance (m).
    assert data["clearance"] is not None and data["clearance"] >= 0.0
    assert all(c is not None for c in data["front"]["clearance"])


# --- failures ------------------------------------------------------------------------------


def one_line_reason(run: Run) -> str:
    lines = run.stderr.splitlines()
    assert len(lines) == 1, run.stderr
    assert lines[0].startswith("hybridplan: "), lines[0]
    return lines[0]


@pytest.mark.parametrize(
    "problem, expected",
    [
        ("missing", "No such file"),
        ("syntax", "invalid TOML"),
        ("unknown key", "limits.velocty: unknown key"),
    ],
)
def test_invalid_scenario_exits_2_with_a_reason(scenes, tmp_path, problem, expected):
    scene = tmp_path / "scene.toml"
    text = scenes["none"].read_text()
    if problem == "syntax":
        scene.write_text(text.replace("[robot]", "[robot"))
    elif problem == "unknown key":
        scene.write_text(text.replace("velocity =", "velocty ="))
    out = tmp_path / "out"
    run = run_main("plan", str(scene), "--out", str(out), "--quiet")
    assert run.code == 2
    reason = one_line_reason(run)
    assert expected in reason and "scene.toml" in reason
    assert run.stdout == ""
    assert not out.exists()  # nothing planned, nothing written


@pytest.mark.parametrize("rate", ["0", "-5", "abc", "inf", "nan"])
def test_bad_rate_exits_2(scenes, tmp_path, rate, capsys):
    with pytest.raises(SystemExit) as exit_info:  # argparse's own exit
        main(["plan", str(scenes["none"]), "--out", str(tmp_path / "out"), "--rate", rate])
    assert exit_info.value.code == 2
    reason = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--rate" in reason and rate in reason
    assert not (tmp_path / "out").exists()


def test_select_overrides_the_file_and_is_reported(scenes, tmp_path):
    args = ["plan", str(scenes["none"]), "--out", str(tmp_path), "--rate", "10", "--quiet"]
    run = run_main(*args, "--select", "fastest", "--no-figures")
    assert run.code == 0, run.stderr
    data = run.result()
    assert data["selection"] == {"rule": "fastest", "bound": None, "met": True}
    T = np.array(data["front"]["objectives"])[:, 0]
    feasible = np.array(data["front"]["violation"]) == 0
    assert T[data["selected"]] == T[feasible].min()
    # A budget no member meets: the nearest is selected, and the file says it was not met.
    run = run_main(*args, "--select", "time<=0.1", "--no-figures")
    assert run.code == 0, run.stderr
    assert run.result()["selection"] == {"rule": "time", "bound": 0.1, "met": False}


def test_bad_select_exits_2(scenes, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:  # argparse's own exit
        main(["plan", str(scenes["none"]), "--out", str(tmp_path / "out"), "--select", "slow"])
    assert exit_info.value.code == 2
    reason = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--select" in reason and "'slow'" in reason and "fastest" in reason


def test_no_feasible_trajectory_exits_1(scenes, tmp_path):
    args = ["plan", str(scenes["infeasible"]), "--out", str(tmp_path), "--rate", "10"]
    run = run_main(*args, "--no-figures")
    assert run.code == 1
    reason = one_line_reason(run)
    assert reason.startswith("hybridplan: too_fast: no feasible trajectory")
    assert run.stdout == ""
    data = run.result()  # the least violating member is still written, for inspection
    assert data["success"] is False
    assert min(data["front"]["violation"]) > 0
    durations = np.array(data["front"]["objectives"])[:, 0]
    assert np.all(durations <= 5 * 0.1 + 1e-9)  # n + 1 = 5 intervals of at most 0.1 s


# --- demo and the two ways to start the command ------------------------------------------


def test_demo_plans_the_paper_benchmark(tmp_path):
    run = run_main("demo", "--out", str(tmp_path), "--no-refine", "--rate", "10", "--quiet")
    assert run.code == 0, run.stderr
    assert run.stdout == ""
    data = run.result()
    assert data["success"] is True
    assert np.allclose(data["trajectory"]["via"], paper.via())
    assert data["config"]["swarm"]["size"] == 100  # the paper's settings
    header, _ = read_csv(tmp_path / "trajectory.csv")
    assert header[1] == "q_joint1 [deg]"
    assert_png(tmp_path / "front.png")


def test_python_dash_m(scenes, tmp_path):
    cmd = [sys.executable, "-m", "hybridplan.cli", "plan", str(scenes["none"])]
    done = subprocess.run(
        [*cmd, "--out", str(tmp_path), "--rate", "10", "--no-figures"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""  # no progress bars when stderr is not a terminal
    assert "small_none" in done.stdout and "wrote" in done.stdout
    assert json.loads((tmp_path / "result.json").read_text())["success"] is True


@pytest.mark.skipif(shutil.which("hybridplan") is None, reason="console script not installed")
def test_console_script(scenes, tmp_path):
    done = subprocess.run(
        [shutil.which("hybridplan"), "plan", str(scenes["none"]), "--out", str(tmp_path)]
        + ["--rate", "10", "--quiet"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == "" and done.stderr == ""
    for name in OUTPUTS:
        assert (tmp_path / name).is_file(), name


# --- plan-many -----------------------------------------------------------------------------

LAST_VIA = {"paper": [55, 35, 30, 10, 70, 25], "copy": [120, 60, 60, 100, 40, 90]}
SUMMARY = ["scene", "status", "T [s]", "S2 [rad/s^3]", "front", "clearance [m]", "seconds"]
SUMMARY += ["folder", "reason"]


def small_example(name: str) -> str:
    """examples/scenarios/<name>.toml with a swarm of 10 for 3 iterations and no refinement."""
    text = (SCENARIOS / f"{name}.toml").read_text()
    for key, value in {"size": 10, "iterations": 3, "repository": 10}.items():
        text, count = re.subn(rf"^{key} = \d+", f"{key} = {value}", text, flags=re.M)
        assert count == 1, key
    text, count = re.subn(r'^refine = "\w+"', 'refine = "none"', text, flags=re.M)
    assert count == 1
    return text


@pytest.fixture(scope="module")
def batch(tmp_path_factory) -> dict[str, Path]:
    """The paper benchmark, scene (c) (three obstacles) and, under other/ with the same stem as
    the first, the benchmark ending at scene (c)'s last via-point (to tell their folders
    apart)."""
    root = tmp_path_factory.mktemp("batch")
    (root / "other").mkdir()
    files = {
        "paper": root / "paper.toml",
        "scene_c": root / "scene_c.toml",
        "copy": root / "other" / "paper.toml",
    }
    files["paper"].write_text(small_example("paper"))
    files["scene_c"].write_text(small_example("scene_c"))
    old, new = "q = [55, 35, 30, 10, 70, 25]", "q = [120, 60, 60, 100, 40, 90]"
    assert files["paper"].read_text().count(old) == 1
    files["copy"].write_text(files["paper"].read_text().replace(old, new))
    return files


FOLDERS = {"paper": "paper", "scene_c": "scene_c", "copy": "paper_2"}


def plan_many_args(files, out: Path, *extra: str) -> list[str]:
    return ["plan-many", *map(str, files), "--out", str(out), "--rate", str(RATE), *extra]


@pytest.fixture(scope="module")
def pooled(batch, tmp_path_factory) -> Run:
    """The three scenes on a local pool of two processes, seed 2."""
    out = tmp_path_factory.mktemp("pooled") / "out"
    return run_main(*plan_many_args(batch.values(), out, "--workers", "2", "--seed", "2"))


def read_summary(out: Path) -> list[dict[str, str]]:
    with (out / "summary.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == SUMMARY
        return list(reader)


def test_plan_many_writes_one_folder_per_scene(pooled):
    assert pooled.code == 0, pooled.stderr
    assert pooled.stderr == ""  # no failures, no progress bar (stderr is not a terminal)
    folders = sorted(p.name for p in pooled.out.iterdir() if p.is_dir())
    assert folders == sorted(FOLDERS.values())
    for folder in folders:
        for name in OUTPUTS:
            assert (pooled.out / folder / name).is_file(), (folder, name)
        assert_png(pooled.out / folder / "joints.png")
        data = json.loads((pooled.out / folder / "result.json").read_text())
        assert data["success"] is True and data["seed"] == 2
        assert data["refinements"] == []  # refine = "none" in the files
    assert_png(pooled.out / "scene_c" / "clearance.png")  # the only scene with obstacles
    assert not (pooled.out / "paper" / "clearance.png").exists()


def test_duplicate_stems_get_distinct_folders(pooled):
    for key in ("paper", "copy"):
        _, rows = read_csv(pooled.out / FOLDERS[key] / "trajectory.csv")
        assert np.allclose(rows[-1, 1:7], LAST_VIA[key]), key  # each file's own last via-point


def test_folder_names_suffix_repeated_stems():
    names = folder_names([Path("a/x.toml"), Path("b/x.toml"), Path("x_2.toml"), Path("y.toml")])
    # x_2 belongs to the file of that stem, so the second x skips it.
    assert names == ["x", "x_3", "x_2", "y"]
    assert folder_names([Path("s.toml")] * 3) == ["s", "s_2", "s_3"]


def test_plan_many_summary_matches_each_result(pooled, batch):
    rows = read_summary(pooled.out)
    assert [row["scene"] for row in rows] == [str(p) for p in batch.values()]
    assert [row["folder"] for row in rows] == [FOLDERS[k] for k in batch]
    for row in rows:
        assert row["status"] == "ok" and row["reason"] == ""
        data = json.loads((pooled.out / row["folder"] / "result.json").read_text())
        objectives = data["front"]["objectives"]
        assert [float(row["T [s]"]), float(row["S2 [rad/s^3]"])] == objectives[data["selected"]]
        assert int(row["front"]) == len(objectives)
        assert float(row["seconds"]) > 0
        if row["folder"] == "scene_c":
            assert float(row["clearance [m]"]) == data["clearance"]
        else:
            assert row["clearance [m]"] == ""  # no obstacles
        # The printed table names the scene and its folder.
        assert str(batch["scene_c"]) in pooled.stdout
        assert str(pooled.out / row["folder"]) in pooled.stdout
    assert f"wrote {pooled.out / 'summary.csv'}" in pooled.stdout


def test_plan_many_writes_what_plan_writes(pooled, batch, tmp_path):
    args = ["plan", str(batch["scene_c"]), "--out", str(tmp_path), "--rate", str(RATE)]
    single = run_main(*args, "--seed", "2", "--quiet", "--no-figures")
    assert single.code == 0, single.stderr
    many = pooled.out / "scene_c"
    assert (many / "trajectory.csv").read_bytes() == (tmp_path / "trajectory.csv").read_bytes()
    ours = json.loads((many / "result.json").read_text())
    theirs = single.result()
    for key in ("front", "selected", "trajectory", "metrics", "clearance", "config"):
        assert ours[key] == theirs[key], key


def test_scheduler_gives_the_same_outputs_as_the_local_pool(pooled, batch, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        args = plan_many_args(
            batch.values(), tmp_path / "out", "--seed", "2", "--quiet", "--no-figures"
        )
        run = run_main(*args, "--scheduler", cluster.scheduler_address)
    assert run.code == 0, run.stderr
    assert run.stdout == ""
    ours, theirs = read_summary(run.out), read_summary(pooled.out)
    drop = ("seconds",)  # wall time, the one column that may differ
    assert [{k: v for k, v in r.items() if k not in drop} for r in ours] == [
        {k: v for k, v in r.items() if k not in drop} for r in theirs
    ]
    for folder in FOLDERS.values():
        a, b = run.out / folder, pooled.out / folder
        assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()
        front_a = json.loads((a / "result.json").read_text())["front"]
        assert front_a == json.loads((b / "result.json").read_text())["front"]


@pytest.fixture(scope="module")
def infeasible_file(scenes) -> Path:
    return scenes["infeasible"]  # name "too_fast", every interval at most 0.1 s


def test_an_invalid_file_among_valid_ones_exits_2(batch, infeasible_file, tmp_path):
    missing = tmp_path / "missing.toml"
    broken = tmp_path / "broken.toml"
    broken.write_text(batch["paper"].read_text().replace("velocity =", "velocty ="))
    files = [batch["paper"], missing, infeasible_file, broken]
    run = run_main(*plan_many_args(files, tmp_path / "out", "--workers", "1", "--no-figures"))
    assert run.code == 2  # an invalid file wins over an infeasible scene (1)
    rows = read_summary(run.out)
    assert [row["status"] for row in rows] == ["ok", "invalid", "infeasible", "invalid"]
    assert [row["folder"] for row in rows] == ["paper", "", "infeasible", ""]
    for name in ("result.json", "trajectory.csv"):  # the others are planned and written
        assert (run.out / "paper" / name).is_file()
        assert (run.out / "infeasible" / name).is_file()
    assert not (run.out / "missing").exists() and not (run.out / "broken").exists()
    assert json.loads((run.out / "infeasible" / "result.json").read_text())["success"] is False
    # One line per failure on stderr, in the order of the files, each with its reason.
    lines = run.stderr.splitlines()
    expected = [
        (missing, "invalid", "No such file"),
        (infeasible_file, "infeasible", "no feasible trajectory"),
        (broken, "invalid", "limits.velocty: unknown key"),
    ]
    assert len(lines) == len(expected), run.stderr
    for line, (path, status, reason) in zip(lines, expected):
        assert line.startswith(f"hybridplan: {path}: {status}: "), line
        assert reason in line
    assert "No such file" in rows[1]["reason"] and "velocty" in rows[3]["reason"]
    assert "-" in run.stdout.splitlines()[3]  # the table marks what a missing file lacks


def test_an_infeasible_scene_exits_1_and_quiet_prints_only_the_reason(
    batch, infeasible_file, tmp_path
):
    files = [infeasible_file, batch["paper"]]
    extra = ("--workers", "1", "--quiet", "--no-figures")
    run = run_main(*plan_many_args(files, tmp_path / "out", *extra))
    assert run.code == 1
    assert run.stdout == ""
    reason = one_line_reason(run)
    assert reason.startswith(f"hybridplan: {infeasible_file}: infeasible: no feasible trajectory")
    assert [row["status"] for row in read_summary(run.out)] == ["infeasible", "ok"]


def test_a_scene_that_raises_is_an_error_and_the_others_go_on(batch, tmp_path, monkeypatch):
    real_plan = many.plan

    def plan_or_fail(via, *args, **kwargs):
        if np.allclose(np.rad2deg(via[-1]), LAST_VIA["copy"]):
            raise ZeroDivisionError("a bug while planning")
        return real_plan(via, *args, **kwargs)

    # --workers 1 plans in this process, where the patch applies.
    monkeypatch.setattr(many, "plan", plan_or_fail)
    files = [batch["copy"], batch["paper"]]  # folders "paper" and "paper_2", in this order
    run = run_main(*plan_many_args(files, tmp_path / "out", "--workers", "1", "--no-figures"))
    assert run.code == 1
    rows = read_summary(run.out)
    assert [row["status"] for row in rows] == ["error", "ok"]
    assert rows[0]["reason"] == "ZeroDivisionError: a bug while planning"
    assert rows[0]["folder"] == "" and not (run.out / "paper").exists()
    assert rows[1]["folder"] == "paper_2" and (run.out / "paper_2" / "result.json").is_file()
    assert one_line_reason(run).endswith(": error: ZeroDivisionError: a bug while planning")


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_counts_the_scenes_on_a_terminal(batch, tmp_path):
    stderr = _Terminal()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
        code = main(plan_many_args([batch["paper"]], tmp_path / "out", "--no-figures"))
    assert code == 0
    assert "scenes" in stderr.getvalue() and "1/1" in stderr.getvalue()


@pytest.mark.parametrize("workers", ["0", "-2", "x"])
def test_bad_workers_exits_2(batch, tmp_path, workers, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(plan_many_args([batch["paper"]], tmp_path / "out", "--workers", workers))
    assert exit_info.value.code == 2
    reason = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--workers" in reason and repr(workers) in reason
    assert not (tmp_path / "out").exists()


def test_workers_and_scheduler_exclude_each_other(batch, tmp_path, capsys):
    args = plan_many_args([batch["paper"]], tmp_path / "out", "--workers", "2")
    with pytest.raises(SystemExit) as exit_info:
        main([*args, "--scheduler", "tcp://127.0.0.1:8786"])
    assert exit_info.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_scheduler_without_distributed_exits_2(batch, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    args = plan_many_args([batch["paper"]], tmp_path / "out", "--scheduler", "tcp://x:8786")
    run = run_main(*args)
    assert run.code == 2
    assert 'pip install "hybridplan[dask]"' in one_line_reason(run)
    assert run.stdout == "" and not run.out.exists()


def test_unreachable_scheduler_exits_2_within_the_connect_timeout(batch, tmp_path):
    pytest.importorskip("distributed")
    address = "tcp://127.0.0.1:1"  # nothing listens on port 1
    extra = ("--scheduler", address, "--connect-timeout", "0.5")
    start = time.perf_counter()
    run = run_main(*plan_many_args([batch["paper"]], tmp_path / "out", *extra))
    assert time.perf_counter() - start < 20  # not Dask's own 30 s
    assert run.code == 2
    reason = one_line_reason(run)
    assert reason.startswith(f"hybridplan: --scheduler {address}: ") and "connect" in reason
    assert "within 0.5 s (--connect-timeout)" in reason
    assert not run.out.exists()


# --- outputs complete or absent, the folder checked first ---------------------------------------


def plain_run(scene: Path, out: Path, *extra: str) -> Run:
    return run_main("plan", str(scene), "--out", str(out), "--rate", "10", "--quiet", *extra)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def test_a_failed_write_leaves_the_earlier_outputs_whole(scenes, tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert plain_run(scenes["none"], out, "--no-figures").code == 0
    before = snapshot(out)

    def disk_full(path, *args, **kwargs):
        Path(path).write_text('{"status": "ok", "fro')  # a first block, then the disk is full
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(export, "write_result_json", disk_full)
    run = plain_run(scenes["none"], out, "--no-figures", "--seed", "5")
    assert run.code == 1
    assert "writing the outputs failed: No space left on device" in one_line_reason(run)
    assert snapshot(out) == before  # the earlier run's files, byte for byte
    assert sorted(p.name for p in out.iterdir()) == sorted(before)  # no staging folder left


def test_an_interrupt_while_writing_leaves_no_half_written_file(scenes, tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert plain_run(scenes["none"], out, "--no-figures").code == 0
    before = snapshot(out)

    def interrupted(path, trajectory, *args, **kwargs):
        Path(path).write_text("t [s],q_joint1 [deg]\n0.0,1.0\n")  # mid-motion
        raise KeyboardInterrupt

    monkeypatch.setattr(export, "write_csv", interrupted)
    run = plain_run(scenes["none"], out, "--no-figures", "--seed", "5")
    assert run.code == 130 and one_line_reason(run) == "hybridplan: interrupted"
    assert snapshot(out) == before and len(list(out.iterdir())) == len(before)


def test_a_failed_summary_exits_1_and_keeps_the_earlier_summary(batch, tmp_path, monkeypatch):
    out = tmp_path / "out"
    args = plan_many_args([batch["paper"]], out, "--workers", "1", "--no-figures", "--quiet")
    assert run_main(*args).code == 0
    before = (out / "summary.csv").read_bytes()

    def disk_full(scenes, path):
        path.write_text("file,sta")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(cli_many, "_write_summary", disk_full)
    run = run_main(*args)
    assert run.code == 1
    assert "writing summary.csv failed: No space left on device" in one_line_reason(run)
    assert (out / "summary.csv").read_bytes() == before
    assert not [p for p in out.iterdir() if p.name.startswith(".hybridplan-")]  # no staging


def test_a_rerun_removes_what_the_earlier_run_wrote_and_this_one_does_not(scenes, tmp_path):
    out = tmp_path / "out"
    (out / "notes.txt").parent.mkdir()
    (out / "notes.txt").write_text("mine")
    assert plain_run(scenes["sphere"], out).code == 0
    assert (out / "clearance.png").is_file()
    assert plain_run(scenes["none"], out).code == 0  # no obstacles: no clearance plot
    assert sorted(p.name for p in out.iterdir()) == sorted([*OUTPUTS, "notes.txt"])
    assert (out / "notes.txt").read_text() == "mine"  # not ours: left alone


def test_a_planted_symlink_is_replaced_not_followed(scenes, tmp_path):
    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    out.mkdir()
    victim.write_text("precious")
    (out / "trajectory.csv").symlink_to(victim)
    assert plain_run(scenes["none"], out, "--no-figures").code == 0
    assert victim.read_text() == "precious"
    assert not (out / "trajectory.csv").is_symlink()
    assert (out / "trajectory.csv").read_text().startswith("t [s],")


@pytest.mark.parametrize(
    ("where", "pattern"),
    [
        ("file", r"exists and is not a folder"),
        ("under a file", r"cannot write the outputs there"),
    ],
)
def test_a_bad_out_is_refused_before_planning(scenes, tmp_path, monkeypatch, where, pattern):
    blocker = tmp_path / "taken"
    blocker.write_text("a file")
    out = blocker if where == "file" else blocker / "out"
    planned = []
    monkeypatch.setattr(single, "plan", lambda *a, **k: planned.append(1))
    run = plain_run(scenes["none"], out)
    assert run.code == 2 and re.search(pattern, one_line_reason(run))
    assert planned == []  # found before planning


def test_an_empty_out_is_refused(scenes, capsys):
    with pytest.raises(SystemExit) as info:
        main(["plan", str(scenes["none"]), "--out", ""])
    assert info.value.code == 2
    assert "empty string" in capsys.readouterr().err


def test_too_many_csv_rows_are_refused_before_planning(scenes, tmp_path, monkeypatch):
    planned = []
    monkeypatch.setattr(single, "plan", lambda *a, **k: planned.append(1))
    for rate in ("1e9", "1e5"):  # 96 GiB of samples; a 650 MB CSV
        run = run_main("plan", str(scenes["none"]), "--out", str(tmp_path), "--rate", rate)
        reason = one_line_reason(run)
        assert run.code == 2 and "rows of trajectory.csv, more than --max-rows" in reason
    assert planned == [] and not any(tmp_path.iterdir())
    # The limit is the user's to raise: 1e5 Hz over at most 25 s is 2,500,001 rows.
    monkeypatch.undo()
    args = ["--rate", "1e5", "--max-rows", "3000000", "--no-figures", "--quiet"]
    assert run_main("plan", str(scenes["infeasible"]), "--out", str(tmp_path), *args).code == 1


def test_control_characters_in_a_name_reach_the_terminal_escaped(tmp_path):
    evil = "evil\\u001b[31m\\nhybridplan: forged"  # TOML escapes: ESC and a newline
    text = scenario_text("x", interval_bounds=(0.05, 0.1)).replace('name = "x"', f'name = "{evil}"')
    path = tmp_path / "evil.toml"
    path.write_text(text)
    run = plain_run(path, tmp_path / "out", "--no-figures")
    assert run.code == 1
    line = one_line_reason(run)  # one line: the newline did not forge a second one
    assert "\x1b" not in run.stderr and "evil\\x1b[31m\\nhybridplan: forged" in line


def test_ctrl_c_is_one_line_and_exit_130(tmp_path):
    scene = SCENARIOS / "scene_c.toml"  # several seconds of planning on its defaults
    process = subprocess.Popen(
        [sys.executable, "-m", "hybridplan", "plan", str(scene), "--out", str(tmp_path / "o")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(3.0)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert stderr == "hybridplan: interrupted\n"
    assert not (tmp_path / "o").exists()  # the folder it created went with the plan


@pytest.mark.parametrize("command", ["plan", "plan-many"])
def test_a_negative_seed_is_exit_2_for_both_commands(scenes, tmp_path, command, capsys):
    with pytest.raises(SystemExit) as info:
        main([command, str(scenes["none"]), "--out", str(tmp_path), "--seed", "-1"])
    assert info.value.code == 2
    assert "--seed" in capsys.readouterr().err


def test_unreadable_files_do_not_stop_plan_many(batch, tmp_path):
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b'[scenario]\nname = "caf\xe9"\n')
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 3000 + "]" * 3000 + "\n")
    files = [latin, batch["paper"], deep]
    run = run_main(*plan_many_args(files, tmp_path / "out", "--workers", "1", "--no-figures"))
    assert run.code == 2
    rows = read_summary(run.out)
    assert [row["status"] for row in rows] == ["invalid", "ok", "invalid"]
    assert "not UTF-8" in rows[0]["reason"] and "nested too deeply" in rows[2]["reason"]
    assert len(run.stderr.splitlines()) == 2


def test_scene_names_that_would_land_on_the_summary_or_the_folder_itself():
    names = folder_names([Path("summary.csv.toml"), Path("..toml"), Path("a/.toml"), Path("x")])
    assert "summary.csv" not in names and all(n not in ("", ".", "..") for n in names)
    assert len(set(names)) == len(names)


def test_a_urdf_without_joints_or_broken_is_one_line(tmp_path):
    (tmp_path / "r.urdf").write_text('<robot name="r"><link name="a"/></robot>')
    (tmp_path / "b.urdf").write_text(
        '<robot name="b"><link name="a"/><joint name="j" type="revolute"><parent link="a"/>'
        '<child link="c"/></joint></robot>'
    )
    for name, pattern in (("r", "has no joints"), ("b", "urdfdom: .*does not specify limits")):
        text = scenario_text("u").replace('model = "puma560"', f'urdf = "{name}.urdf"')
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        done = subprocess.run(
            [sys.executable, "-m", "hybridplan", "plan", str(path), "--out", str(tmp_path / "o")],
            capture_output=True,
            text=True,
        )
        assert done.returncode == 2
        lines = done.stderr.splitlines()
        assert len(lines) == 1 and re.search(pattern, lines[0]), done.stderr
