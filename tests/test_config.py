"""Configuration: every setting is checked when it is made, with a message naming it.

A wrong type or value is an :class:`InvalidInput` at construction, never a setting that is
silently taken to mean something else (``self_collision="no"`` is truthy) or an error from deep
inside numpy later (``seed=-1``).
"""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hybridplan as hp
from hybridplan import config as cfg
from hybridplan.errors import InvalidInput

# What each setting is: (class, field, kind, low, high) with kind in bool, int, number,
# choice (``low`` then holds the choices); a number's bounds are inclusive unless listed in OPEN.
SETTINGS = [
    (hp.SwarmConfig, "size", "int", 1, cfg.MAX_SWARM_SIZE),
    (hp.SwarmConfig, "repository", "int", 1, cfg.MAX_REPOSITORY),
    (hp.SwarmConfig, "iterations", "int", 1, cfg.MAX_ITERATIONS),
    (hp.SwarmConfig, "grid_divisions", "int", 1, cfg.MAX_GRID_DIVISIONS),
    (hp.SwarmConfig, "grid_inflation", "number", 0.0, None),
    (hp.SwarmConfig, "mutation_rate", "number", 0.0, 1.0),
    (hp.SwarmConfig, "leader_pressure", "number", 0.0, None),
    (hp.SwarmConfig, "deletion_pressure", "number", 0.0, None),
    (hp.SwarmConfig, "cognitive", "number", 0.0, None),
    (hp.SwarmConfig, "social", "number", 0.0, None),
    (hp.SwarmConfig, "inertia_c1", "number", None, None),
    (hp.SwarmConfig, "inertia_c2", "number", None, None),
    (hp.SwarmConfig, "time_scaling", "bool", None, None),
    (hp.SwarmConfig, "give_up", "number", 0.0, 1.0),
    (hp.SwarmConfig, "fast_leaders", "number", 0.0, 1.0),
    (hp.SwarmConfig, "trim", "choice", cfg.TRIMS, None),
    (hp.RefineConfig, "members", "choice", ("all", "selected"), None),
    (hp.RefineConfig, "budget", "choice", ("time", "jerk"), None),
    (hp.RefineConfig, "anchors", "bool", None, None),
    (hp.RefineConfig, "fill_gaps", "int", 0, cfg.MAX_FILL_GAPS),
    (hp.RefineConfig, "max_rounds", "int", 1, cfg.MAX_ROUNDS),
    (hp.RefineConfig, "max_iterations", "int", 1, cfg.MAX_IPOPT_ITERATIONS),
    (hp.RefineConfig, "tolerance", "number", 0.0, 1.0),
    (hp.PlannerConfig, "seed", "int", 0, cfg.MAX_SEED),
    (hp.PlannerConfig, "virtual_points", "choice", ("free", "midpoint"), None),
    (hp.PlannerConfig, "margin", "number", 0.0, None),
    (hp.PlannerConfig, "collision_resolution", "number", cfg.MIN_COLLISION_RESOLUTION, None),
    (hp.PlannerConfig, "self_collision", "bool", None, None),
    (hp.PlannerConfig, "workers", "int", 1, cfg.MAX_WORKERS),
    (hp.ShapeConfig, "steps", "int", 3, cfg.MAX_SHAPE_STEPS),
    (hp.ShapeConfig, "points", "int", 0, cfg.MAX_SHAPE_POINTS),
]
# Bounds that exclude their end: (field, "low" or "high").
OPEN = {("mutation_rate", "low"), ("tolerance", "low"), ("tolerance", "high")}
PREFIX = {
    hp.SwarmConfig: "swarm.",
    hp.RefineConfig: "refine ",
    hp.PlannerConfig: "",
    hp.ShapeConfig: "shape ",
}


def test_the_table_covers_every_setting():
    for cls in PREFIX:
        listed = {name for owner, name, *_ in SETTINGS if owner is cls}
        # Checked apart: nested configurations, bounds pairs, the tolerance's shapes
        # (tests/optimize/test_shape.py), the selection rule (tests/optimize/test_selection.py).
        own = {f.name for f in fields(cls)} - {"swarm", "interval_bounds", "refine", "shape"}
        own -= {"select"}
        if cls is hp.ShapeConfig:
            own -= {"tolerance"}
        assert listed == own, cls


def wrong_values(name: str, kind: str, low: object, high: object):
    """Values the setting ``name`` of ``kind`` within ``[low, high]`` may not take."""
    text = st.sampled_from(["no", "yes", "false", "1", "0.5", ""])
    junk = st.one_of(text, st.none(), st.just([1]), st.just(1j), st.just(object()))
    if kind == "bool":
        return st.one_of(junk, st.integers(0, 1), st.floats(allow_nan=True))
    if kind == "choice":
        return st.one_of(junk, st.text(max_size=8).filter(lambda v: v not in low), st.integers())
    out = [junk, st.booleans(), st.just(math.nan), st.just(math.inf), st.just(-math.inf)]
    if kind == "int":
        out.append(st.floats(-10.0, 10.0))  # 1.0 is a float, not a count
        if low is not None:
            out.append(st.integers(max_value=low - 1))
        if high is not None:
            out.append(st.integers(min_value=high + 1, max_value=high * 10 + 10))
        return st.one_of(*out)
    if low is not None:
        inside = (name, "low") not in OPEN
        out.append(st.floats(max_value=low, exclude_max=inside, allow_infinity=False))
    if high is not None:
        inside = (name, "high") not in OPEN
        out.append(st.floats(min_value=high, exclude_min=inside, allow_infinity=False))
    return st.one_of(*out)


@st.composite
def bad_settings(draw):
    cls, name, kind, low, high = draw(st.sampled_from(SETTINGS))
    values = wrong_values(name, kind, low, high)
    if name == "workers":  # None is its default: this process
        values = values.filter(lambda v: v is not None)
    return cls, name, draw(values)


@settings(max_examples=300, deadline=None)
@given(bad_settings())
def test_a_wrong_setting_is_refused_naming_it(case):
    cls, name, value = case
    with pytest.raises(InvalidInput) as info:
        cls(**{name: value})
    message = str(info.value)
    assert message.startswith(f"{PREFIX[cls]}{name} must be"), message
    assert "got" in message and "\n" not in message


@pytest.mark.parametrize(
    ("make", "pattern"),
    [
        (lambda: hp.PlannerConfig(self_collision="no"), r"self_collision must be True or False"),
        (lambda: hp.PlannerConfig(seed=-1), r"seed must be an integer in 0\.\.\d+, got -1"),
        (lambda: hp.PlannerConfig(seed=2**64), r"seed must be an integer in 0\.\."),
        (lambda: hp.SwarmConfig(size=100_000_000), r"swarm\.size must be an integer in 1\.\.5000"),
        (lambda: hp.SwarmConfig(cognitive="1.0"), r"swarm\.cognitive must be a finite number"),
        (lambda: hp.SwarmConfig(social=math.nan), r"swarm\.social must be a finite number"),
        (lambda: hp.PlannerConfig(collision_resolution=1e-9), r"collision_resolution must be"),
        (
            lambda: hp.PlannerConfig(interval_bounds=(1e-300, 1e300)),
            r"interval_bounds must lie within \[1e-06, 1e\+06\] s",
        ),
    ],
)
def test_the_reported_cases(make, pattern):
    with pytest.raises(InvalidInput, match=pattern):
        make()


def test_settings_within_range_are_kept_as_given():
    swarm = hp.SwarmConfig(size=np.int64(5000), repository=2000, mutation_rate=1.0)
    assert swarm.size == 5000 and swarm.mutation_rate == 1.0
    config = hp.PlannerConfig(seed=2**64 - 1, collision_resolution=1e-4, self_collision=True)
    assert config.seed == 2**64 - 1 and config.self_collision is True
    assert hp.RefineConfig(fill_gaps=0, tolerance=1e-12).fill_gaps == 0
