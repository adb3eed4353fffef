"""The HTML animation: its frames against the batch kinematics, and the page in a real
headless Chromium (the arm and the obstacles drawn, not a blank page)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import hybridplan as hp
from hybridplan import paper, plotting
from hybridplan.cli import main
from hybridplan.collision import kinematics

EXAMPLES = Path(__file__).parents[1] / "examples" / "scenarios"
FAST = hp.PlannerConfig(seed=0, swarm=hp.SwarmConfig(size=10, iterations=3, repository=10))


@pytest.fixture(scope="module")
def scene():
    via, obstacles = paper.obstacle_scene("a")
    robot = hp.puma560()
    result = hp.plan(via, obstacles, limits=paper.limits(), robot=robot, config=FAST)
    return robot, obstacles, result


def test_every_frame_draws_the_boxes_where_the_batch_kinematics_puts_them(scene):
    robot, obstacles, result = scene
    figure = plotting.animation_figure(robot, result.trajectory, obstacles, frames=12)
    assert len(figure.frames) == 12
    times = np.linspace(0.0, result.trajectory.duration, 12)
    # Independently of Pinocchio (which the page's corners come from): the box centres of the
    # collision checker's batch kinematics.
    _, centres = kinematics.link_frames(robot, robot.links, result.trajectory(times))
    for frame, expected in zip(figure.frames, centres, strict=True):
        mesh = frame.data[0]
        corners = np.column_stack([mesh.x, mesh.y, mesh.z]).reshape(len(robot.links), 8, 3)
        np.testing.assert_allclose(corners.mean(axis=1), expected, atol=1e-12)
    names = [trace.name for trace in figure.data]
    assert names.count("obstacle 0") == 1 and "end-effector path" in names
    slider = figure.layout.sliders[0]
    assert [float(step.label) for step in slider.steps] == pytest.approx(times, abs=5e-3)
    with pytest.raises(hp.InvalidInput, match="frames"):
        plotting.animation_figure(robot, result.trajectory, obstacles, frames=1)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine (.ci/run installs it)")
def test_the_page_shows_the_arm_and_the_obstacles_in_headless_chromium(tmp_path):
    from matplotlib.image import imread

    scenario = tmp_path / "scene_a.toml"
    text = (EXAMPLES / "scene_a.toml").read_text()
    for key, value in {"size": 10, "iterations": 3, "repository": 10}.items():
        text, count = re.subn(rf"^{key} = \d+", f"{key} = {value}", text, flags=re.M)
        assert count == 1, key
    scenario.write_text(text)
    out = tmp_path / "out"
    args = ["plan", str(scenario), "--out", str(out), "--quiet", "--no-figures", "--no-refine"]
    assert main([*args, "--rate", "10", "--html"]) == 0
    page = out / "animation.html"
    assert page.stat().st_size > 1_000_000  # plotly.js inside: no network needed
    shot = tmp_path / "shot.png"
    command = [
        CHROMIUM,
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader",
        "--window-size=1000,800",
        "--virtual-time-budget=15000",
        "--hide-scrollbars",
        f"--screenshot={shot}",
        page.as_uri(),
    ]
    subprocess.run(command, check=True, capture_output=True, timeout=120)
    pixels = imread(shot)[..., :3]
    assert pixels.shape[:2] == (800, 1000)
    # The scene, without the legend's colour swatches (top right) and the slider (bottom).
    scene = pixels[150:650, :840]
    r, g, b = (scene[..., c] for c in range(3))
    # The arm's boxes are blue, the obstacles red (plotting.animation's colours, shaded).
    blue = (b > r + 0.25) & (b > g + 0.1)
    red = (r > g + 0.25) & (r > b + 0.25)
    assert blue.sum() > 1000, f"no arm on the page ({blue.sum()} blue pixels)"
    assert red.sum() > 300, f"no obstacle on the page ({red.sum()} red pixels)"
    assert np.mean(scene.sum(axis=-1) < 2.9) > 0.05  # not a blank page
