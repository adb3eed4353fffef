"""Penetration depth of a link box and an obstacle, from their support functions.

coal's EPA is not to be trusted on its own: with tight tolerances it returned a depth of 24.75
mm for a box and a cylinder whose overlap cannot exceed 18.15 mm (54.18 mm against 44.67 mm in
the tests), and on curved shapes it also comes out short. The depth is the smallest overlap
extent over all directions: along a unit ``u``, ``s(u) = h_link(u) + h_obstacle(-u)`` (``h`` the
support function) is how far the obstacle must move along ``u`` to clear the link, so every
``s(u)`` bounds the depth from above and the minimum equals it. :func:`penetration` evaluates
``s`` at EPA's normals, at the shapes' own axes and their cross products (the separating axes,
where a box's depth is attained exactly) and at a spread of directions, then descends from the
best of them; the result never exceeds the overlap along any direction tried, so it can only be
an upper bound of the true depth, and it is the true depth wherever the descent reaches the
minimum.

Written by hand because coal offers EPA alone and no support-function queries from Python.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .shapes import Box, Capsule, ConvexObstacle, Cylinder, box_support

_SPREAD = 256  # directions spread over the sphere, beside the shapes' own
_KEEP = 6  # the best directions descended from
_STEPS = 60
# A depth within this (m, relative beyond 1 m) of an overlap that bounds it is taken as it is:
# EPA (to 1e-8 m) agrees with the overlap along its own normal to within a few 1e-9 m.
AGREE = 1e-7


def _spread(count: int) -> np.ndarray:
    """``count`` unit vectors ``(count, 3)`` spread evenly over the sphere (Fibonacci)."""
    i = np.arange(count) + 0.5
    polar = np.arccos(1.0 - 2.0 * i / count)
    turn = np.pi * (1.0 + 5.0**0.5) * i
    return np.column_stack(
        [np.cos(turn) * np.sin(polar), np.sin(turn) * np.sin(polar), np.cos(polar)]
    )


_DIRECTIONS = _spread(_SPREAD)


def _axes(part: ConvexObstacle) -> np.ndarray:
    """The obstacle's own directions ``(k, 3)``: a box's edges, a cylinder's or capsule's axis."""
    if isinstance(part, Box):
        assert part.rotation is not None  # __post_init__ stores the identity for None
        return part.rotation.T
    if isinstance(part, (Cylinder, Capsule)):
        assert part.rotation is not None
        return part.rotation[:, 2][None]
    return np.zeros((0, 3))


def overlap(
    R: np.ndarray,
    c: np.ndarray,
    half: np.ndarray,
    part: ConvexObstacle,
    u: np.ndarray,
    rounding: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The overlap extent ``s(u)`` ``(k,)`` (m) of the link box (half extents ``half``, centre
    ``c``, axes the columns of ``R``, rounded by ``rounding``) and ``part`` along unit
    directions ``u`` ``(k, 3)``, and the deepest points of the link and of the obstacle along
    them ``(k, 3)``."""
    deep_link = box_support(R, c, half, u)
    if rounding:
        deep_link = deep_link + rounding * u
    deep_part = part.support(-u)
    return np.einsum("ij,ij->i", u, deep_link - deep_part), deep_link, deep_part


def penetration(
    R: np.ndarray,
    c: np.ndarray,
    half: np.ndarray,
    part: ConvexObstacle,
    guesses: Sequence[np.ndarray] = (),
    rounding: float = 0.0,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Depth (m, > 0), the deepest point of the link and of the obstacle (world frame) and the
    unit normal from the link toward the obstacle, for the link box of half extents ``half``
    centred at ``c`` with axes the columns of ``R`` and rounded by ``rounding``, overlapping
    ``part``. ``guesses`` are directions worth trying first (EPA's normals)."""
    link_axes = R.T
    own = _axes(part)
    # Cross products of every link axis with every obstacle axis, written out (np.cross costs
    # more than the rest of the first pass here).
    a, b = link_axes[:, None, :], own[None, :, :]
    crossed = np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    ).reshape(-1, 3)
    tried = [np.asarray(g, dtype=float).reshape(1, 3) for g in guesses]
    u = np.concatenate([*tried, link_axes, -link_axes, own, -own, crossed, -crossed, _DIRECTIONS])
    length = np.sqrt(np.einsum("ij,ij->i", u, u))
    keep = np.isfinite(length) & (length > 1e-9)
    u = u[keep] / length[keep, None]

    def along(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return overlap(R, c, half, part, u, rounding)

    s, deep_link, deep_part = along(u)
    if guesses and s[0] <= s.min() + AGREE * max(1.0, s[0]):
        # The first guess (EPA's normal) is where the overlap is least of all directions tried:
        # its overlap is the depth, without a descent.
        return float(s[0]), deep_link[0], deep_part[0], u[0]
    best = np.argsort(s)[:_KEEP]
    u, s, deep_link, deep_part = u[best], s[best], deep_link[best], deep_part[best]
    step = np.full(u.shape[0], 0.2)  # rad, per direction: longer after a gain, shorter after none
    for _ in range(_STEPS):
        # Two moves per direction: down the tangential gradient of s (the difference of the
        # deepest points, less its radial part), and to the direction of that difference itself
        # (where the minimum lies, the difference is the depth along its own direction).
        gap = deep_link - deep_part
        tangent = gap - np.einsum("ij,ij->i", gap, u)[:, None] * u
        size = np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-300)
        down = u - step[:, None] * tangent / size
        aimed = gap / np.maximum(np.linalg.norm(gap, axis=1, keepdims=True), 1e-300)
        gained = np.zeros(u.shape[0], bool)
        for trial in (down / np.linalg.norm(down, axis=1, keepdims=True), aimed):
            s_t, link_t, part_t = along(trial)
            better = s_t < s
            gained |= better
            u = np.where(better[:, None], trial, u)
            s = np.where(better, s_t, s)
            deep_link = np.where(better[:, None], link_t, deep_link)
            deep_part = np.where(better[:, None], part_t, deep_part)
        step = np.where(gained, np.minimum(1.5 * step, 0.5), 0.5 * step)
    k = int(np.argmin(s))
    return float(s[k]), deep_link[k], deep_part[k], u[k]
