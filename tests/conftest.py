"""Shared helpers and fixtures of the test suite.

The tree mirrors the package, one folder per stage (``trajectory/``, ``robot/``,
``collision/``, ``optimize/``, ``execution/``, ``io/``), with the façade, the command line, the
examples and the documentation at the top. pytest puts this folder on ``sys.path``, so a test
module imports the helpers below with ``from conftest import ...``.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from hypothesis import settings

import hybridplan as hp

# Property tests draw the same examples on every machine and every run (CI lands or not on one
# run; a failure must reproduce). HYPOTHESIS_PROFILE=explore draws new examples each run.
settings.register_profile("fixed", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "fixed"))

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SCENARIOS = EXAMPLES / "scenarios"
DOCS = ROOT / "docs"

# The paper benchmark with a small swarm: the plans several test modules share.
PAPER_SWARM = hp.SwarmConfig(size=20, iterations=10, repository=20)
PAPER_SEED = 1


def load_script(name: str) -> ModuleType:
    """The example script ``examples/<name>.py`` as a module (examples/ is not a package)."""
    path = EXAMPLES / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"example_{name}", path)
    assert spec is not None and spec.loader is not None, path
    module = importlib.util.module_from_spec(spec)
    # Registered first, as importlib's own recipe does: dataclasses look their module up there.
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def random_configurations(
    robot: hp.Robot, rng: np.random.Generator, k: int, *, with_zero: bool = False
) -> np.ndarray:
    """``k`` configurations ``(k, dof)`` drawn uniformly within the robot's position limits,
    after the zero configuration when ``with_zero``."""
    low, high = robot.position_limits.T
    Q = rng.uniform(low, high, (k, robot.dof))
    return np.vstack([np.zeros(robot.dof), Q]) if with_zero else Q


def paper_config(refine: str = "none") -> hp.PlannerConfig:
    """The small-swarm configuration of the shared paper-benchmark plans."""
    return hp.PlannerConfig(
        swarm=PAPER_SWARM,
        seed=PAPER_SEED,
        interval_bounds=hp.paper.INTERVAL_BOUNDS,
        refine=refine,
    )


@pytest.fixture(scope="session")
def paper_swarm() -> hp.PlanResult:
    """The obstacle-free paper benchmark planned by the swarm alone (:func:`paper_config`)."""
    return hp.plan(hp.paper.via(), limits=hp.paper.limits(), config=paper_config())


@pytest.fixture(scope="session")
def paper_hybrid() -> hp.PlanResult:
    """The same plan with every member refined, two anchors and the gap fillers."""
    return hp.plan(hp.paper.via(), limits=hp.paper.limits(), config=paper_config("all"))
