"""The broad phase: cheap, vectorised bounds on every pair's distance at a batch of samples.

Per link-obstacle pair, the exact signed distance from the link box to the obstacle's
bounding-sphere centre, minus the obstacle's outer and inner radii, brackets the pair's distance
(exact for spheres); per self-collision pair, the distance between the two box centres minus
their outer and inner radii. The narrow phase (:mod:`.narrowphase`) runs GJK only for the pairs
whose bracket can still decide something.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..robot import LinkBox
from .shapes import Box, Capsule, ConvexObstacle, Cylinder, Sphere


def _inner_radius(part: object) -> float:
    """Radius of a sphere about the part's bounding-sphere centre that lies inside the part."""
    if isinstance(part, Sphere):
        return float(part.radius)
    if isinstance(part, Box):
        return float(np.min(part.size)) / 2.0
    if isinstance(part, Cylinder):
        return float(min(part.radius, part.length / 2.0))
    if isinstance(part, Capsule):
        return float(part.radius)
    return 0.0  # a convex hull: its centroid is inside, with no radius to spare


class PairBounds:
    """Lower and upper bounds on the signed distance of every pair, for link boxes ``links``,
    convex obstacle parts ``parts`` and the self-collision pairs ``self_pairs`` (index pairs
    into ``links``); call it on the link frames of a batch of samples."""

    def __init__(
        self,
        links: Sequence[LinkBox],
        parts: Sequence[ConvexObstacle],
        self_pairs: Sequence[tuple[int, int]],
    ) -> None:
        self.link_half = np.stack([b.half_extents for b in links])
        spheres = [p.bounding_sphere() for p in parts]
        self.center = np.array([c for c, _ in spheres]).reshape(-1, 3)
        self.outer = np.array([r for _, r in spheres])
        self.inner = np.array([_inner_radius(p) for p in parts])
        self.self_pairs = list(self_pairs)
        self.link_inner = np.min(self.link_half, axis=1)
        self.link_outer = np.linalg.norm(self.link_half, axis=1)

    def __call__(self, frames: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds ``(k, P)`` on every pair's signed distance: the ``L * O``
        link-obstacle pairs (row-major), then half of each self-collision pair's distance.

        With ``s`` the exact signed distance from a link box to an obstacle's sphere centre,
        the obstacle lies within its bounding radius of that centre and contains a ball of its
        inner radius around it, so ``s - r_out <= distance <= s - r_in``. For a sphere obstacle
        both are the exact distance and GJK is not needed at all.
        """
        rot, centre = frames  # (k, L, 3, 3), (k, L, 3)
        rel = self.center[None, None, :, :] - centre[:, :, None, :]  # (k, L, O, 3)
        # The obstacle centre in the box frame, R^T rel, written out (einsum was slower here).
        rt = rot[:, :, None]
        local = np.abs(
            rt[..., 0, :] * rel[..., 0:1]
            + rt[..., 1, :] * rel[..., 1:2]
            + rt[..., 2, :] * rel[..., 2:3]
        )
        excess = local - self.link_half[None, :, None, :]
        outside = np.linalg.norm(np.maximum(excess, 0.0), axis=-1)
        inside = np.minimum(excess.max(axis=-1), 0.0)  # minus the depth when inside
        signed = outside + inside
        lower = (signed - self.outer[None, None, :]).reshape(rot.shape[0], -1)
        upper = (signed - self.inner[None, None, :]).reshape(rot.shape[0], -1)
        if self.self_pairs:
            a, b = np.array(self.self_pairs).T
            gap = np.linalg.norm(centre[:, a] - centre[:, b], axis=-1)
            lower = np.concatenate(
                [lower, 0.5 * (gap - self.link_outer[a] - self.link_outer[b])], 1
            )
            upper = np.concatenate(
                [upper, 0.5 * (gap - self.link_inner[a] - self.link_inner[b])], 1
            )
        return lower, upper
