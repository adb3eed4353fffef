"""Penetration depths checked against independent computations.

Box and sphere have a closed form; two boxes have the separating-axis theorem (the depth of two
convex polytopes is their least overlap over the face normals and the edge cross products),
computed here from the boxes' corners. A box and a cylinder or capsule are bracketed: from above
by the least overlap over 5,000 directions of the shapes' sampled surfaces, from below by the
deepest sampled point of one shape inside the other (to clear the other shape it must move at
least that far).
"""

from __future__ import annotations

import coal
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import hybridplan as hp
from hybridplan.collision.narrowphase import NarrowPhase
from hybridplan.robot import LinkBox

SIGNS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)


def fibonacci(count: int) -> np.ndarray:
    i = np.arange(count) + 0.5
    polar, turn = np.arccos(1 - 2 * i / count), np.pi * (1 + 5**0.5) * i
    return np.column_stack(
        [np.cos(turn) * np.sin(polar), np.sin(turn) * np.sin(polar), np.cos(polar)]
    )


def precise_distance(half, R, c, part) -> float:
    """The checker's signed distance of the link box ``(half, R, c)`` and ``part``."""
    narrow = NarrowPhase([LinkBox("link", 0, half)], [part], [])
    return narrow.precise((R[None, None], c[None, None]), 0, 0, 0)[0]


def corners(half, R, c) -> np.ndarray:
    return c + (SIGNS * half) @ R.T


def box_sphere_depth(half, R, c, center, radius) -> float:
    """Closed form: the radius less the signed distance from the centre to the box."""
    q = np.abs((center - c) @ R) - half
    signed = np.linalg.norm(np.maximum(q, 0.0)) + min(q.max(), 0.0)
    return radius - signed


def sat_depth(a: np.ndarray, b: np.ndarray, axes_a: np.ndarray, axes_b: np.ndarray) -> float:
    """Least overlap of the corner sets ``a`` and ``b`` over the separating axes."""
    crossed = np.cross(axes_a[:, None], axes_b[None, :]).reshape(-1, 3)
    axes = np.vstack([axes_a, axes_b, crossed])
    axes = axes[np.linalg.norm(axes, axis=1) > 1e-9]
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    pa, pb = a @ axes.T, b @ axes.T
    overlap = np.minimum(pa.max(0) - pb.min(0), pb.max(0) - pa.min(0))
    return float(overlap.min())


def surface(part, count: int = 720) -> np.ndarray:
    """Points of a cylinder's rims or of a capsule's spheres' extremes, world frame: their
    convex hull is the shape to within ``r (1 - cos(pi / count))``."""
    phi = np.linspace(0, 2 * np.pi, count, endpoint=False)
    circle = np.column_stack([np.cos(phi), np.sin(phi), np.zeros(count)]) * part.radius
    h = part.length / 2
    if isinstance(part, hp.Cylinder):
        local = np.vstack([circle + [0, 0, h], circle - [0, 0, h]])
    else:
        ball = fibonacci(count) * part.radius
        local = np.vstack([ball + [0, 0, h], ball - [0, 0, h]])
    return part.center + local @ part.rotation.T


def inside_depth(points: np.ndarray, part) -> np.ndarray:
    """Distance from each point inside ``part`` (cylinder or capsule) to its surface (0 out)."""
    local = (points - part.center) @ part.rotation
    h = part.length / 2
    if isinstance(part, hp.Cylinder):
        margin = np.minimum(
            part.radius - np.hypot(local[:, 0], local[:, 1]), h - np.abs(local[:, 2])
        )
    else:
        along = np.clip(local[:, 2], -h, h)
        margin = part.radius - np.linalg.norm(
            local - np.column_stack([0 * along, 0 * along, along]), axis=1
        )
    return np.maximum(margin, 0.0)


def bracket(half, R, c, part) -> tuple[float, float]:
    """``(lower, upper)`` bounds of the depth of the box and the cylinder or capsule."""
    box_points = corners(half, R, c)
    hull = surface(part)
    u = fibonacci(5000)
    upper = float(np.min((box_points @ u.T).max(0) - (hull @ u.T).min(0)))
    rng = np.random.default_rng(0)
    inner = c + (rng.uniform(-1, 1, (20000, 3)) * half) @ R.T
    lower = float(inside_depth(inner, part).max())
    return lower, upper


def random_pose(rng: np.random.Generator, spread: float) -> tuple[np.ndarray, np.ndarray]:
    return Rotation.random(random_state=rng).as_matrix(), rng.normal(0.0, spread, 3)


def overlapping(draw, make_part):
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    half = rng.uniform(0.03, 0.2, 3)
    R, c = random_pose(rng, 0.03)
    Rp, cp = random_pose(rng, 0.08)
    return half, R, c, make_part(rng, Rp, cp)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_box_and_sphere_depth_is_the_closed_form(data):
    half, R, c, sphere = overlapping(
        data.draw, lambda rng, Rp, cp: hp.Sphere(rng.uniform(0.02, 0.1), cp)
    )
    exact = box_sphere_depth(half, R, c, sphere.center, sphere.radius)
    d = precise_distance(half, R, c, sphere)
    if exact > 1e-6:
        assert -d == pytest.approx(exact, abs=2e-7)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_two_boxes_depth_is_the_separating_axis_overlap(data):
    half, R, c, box = overlapping(
        data.draw,
        lambda rng, Rp, cp: hp.Box(rng.uniform(0.05, 0.3, 3), cp, Rp),
    )
    exact = sat_depth(
        corners(half, R, c), corners(box.size / 2, box.rotation, box.center), R.T, box.rotation.T
    )
    d = precise_distance(half, R, c, box)
    if exact > 1e-6:
        assert -d == pytest.approx(exact, abs=2e-7)


@settings(max_examples=30, deadline=None)
@given(st.data(), st.sampled_from(["cylinder", "capsule"]))
def test_box_and_round_shape_depth_lies_within_independent_bounds(data, kind):
    cls = hp.Cylinder if kind == "cylinder" else hp.Capsule
    half, R, c, part = overlapping(
        data.draw, lambda rng, Rp, cp: cls(rng.uniform(0.02, 0.08), rng.uniform(0.1, 0.4), cp, Rp)
    )
    d = precise_distance(half, R, c, part)
    lower, upper = bracket(half, R, c, part)
    if lower > 1e-6:  # overlapping for sure
        assert lower - 1e-9 <= -d <= upper + 1e-6, (lower, -d, upper)


def test_the_depth_epa_overestimated_is_corrected():
    # A box and a cylinder where coal's EPA with tight tolerances claims 54.18 mm.
    half = np.array([0.04452485557977692, 0.043951894449774924, 0.1297975386082832])
    R = Rotation.from_quat(
        [-0.04057029230123291, 0.4863940136843814, 0.8653429104918469, -0.11382689531077385]
    ).as_matrix()
    Rc = Rotation.from_quat(
        [0.8201062209531809, -0.48846005631596545, 0.05777710305201811, 0.2923941964208817]
    ).as_matrix()
    cylinder = hp.Cylinder(
        0.04, 0.2, [-0.008188794936717618, 0.12278884976980722, 0.1576925396532509], Rc
    )
    request = coal.DistanceRequest()
    request.gjk_tolerance, request.epa_tolerance = 1e-10, 1e-8
    raw = coal.distance(
        coal.Box(*(2 * half)),
        coal.Transform3s(R, np.zeros(3)),
        cylinder.coal_geometry(),
        coal.Transform3s(Rc, cylinder.center),
        request,
        coal.DistanceResult(),
    )
    lower, upper = bracket(half, R, np.zeros(3), cylinder)
    assert -raw > upper + 5e-3  # EPA's claim is impossible: some direction clears in less
    d = precise_distance(half, R, np.zeros(3), cylinder)
    assert lower <= -d <= upper + 1e-6
