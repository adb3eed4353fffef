"""The broad phase: cheap, vectorised bounds on every pair's distance at a batch of samples.

Per link-obstacle pair, the exact signed distance from the link box to the obstacle's
bounding-sphere centre, minus the obstacle's outer and inner radii, brackets the pair's distance
(exact for spheres; for a link box with rounded edges the larger of its two parts' distances,
which the narrow phase reports too); per self-collision pair, the distance between the two box
centres minus their outer and inner radii. The narrow phase (:mod:`.narrowphase`) runs GJK
only for the pairs whose bracket can still decide something.

With many obstacles the brackets are computed only for each box's nearest obstacles, found in a
k-d tree of their centres (scipy's ``cKDTree``): every other obstacle's centre is farther from
the box centre than the last of them, which bounds its distance from below, and a box with
more obstacles near than that is bracketed against all of them. The cost of a sample then grows
with the obstacles near the arm, not with all of them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from .._compiled import kernel_array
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


# More obstacle parts than this are searched in a k-d tree, for this many nearest per piece of
# a box; a box is covered by pieces of at most PIECE metres half-extent along each axis.
TREE_FROM = 32
NEAREST = 8
PIECE = 0.2
# Box obstacles are also bracketed by their separating gap with a link box where the other
# bounds put the pair within this many metres (PairBounds._separating_gap).
SEPARATING_BELOW = 0.1


def _signed(
    rot: np.ndarray, centre: np.ndarray, half: np.ndarray, points: np.ndarray
) -> np.ndarray:
    """Signed distance from boxes ``a`` (rotations ``rot (A, 3, 3)``, centres ``centre (A, 3)``,
    half extents ``half[a % H]`` of ``(H, 3)``) to the points ``points[a % P]`` of ``(P, N, 3)``:
    ``(A, N)``. The cycling rows broadcast: ``H`` and ``P`` are 1, ``A`` or a divisor of ``A``
    (``A = k L`` boxes of ``L`` links against ``(L, 3)`` half extents)."""
    out = np.empty((rot.shape[0], points.shape[1]))
    rot, centre, half, points = (kernel_array(v) for v in (rot, centre, half, points))
    _signed_rows(rot, centre, half, points, out)
    return out


@njit(cache=True)
def _signed_rows(
    rot: np.ndarray, centre: np.ndarray, half: np.ndarray, points: np.ndarray, out: np.ndarray
) -> None:
    """:func:`_signed` into ``out``; compiled (numba): over numpy arrays each of its fifteen
    operations was a pass over every box-point pair."""
    n_half, n_points = half.shape[0], points.shape[0]
    for a in range(rot.shape[0]):
        h, pts = half[a % n_half], points[a % n_points]
        for n in range(pts.shape[0]):
            r0 = pts[n, 0] - centre[a, 0]
            r1 = pts[n, 1] - centre[a, 1]
            r2 = pts[n, 2] - centre[a, 2]
            outside = 0.0
            inside = -np.inf
            for c in range(3):  # the point in the box frame, R^T rel
                excess = abs(rot[a, 0, c] * r0 + rot[a, 1, c] * r1 + rot[a, 2, c] * r2) - h[c]
                outside += max(excess, 0.0) ** 2
                inside = max(inside, excess)
            out[a, n] = np.sqrt(outside) + min(inside, 0.0)  # minus the depth when inside


@njit(cache=True)
def _separating_rows(
    rot: np.ndarray,
    centre: np.ndarray,
    link: np.ndarray,
    box: np.ndarray,
    box_rot: np.ndarray,
    box_centre: np.ndarray,
    link_half: np.ndarray,
    box_half: np.ndarray,
    out: np.ndarray,
) -> None:
    """:meth:`PairBounds._separating_gap` into ``out``, one pair at a time (compiled: over
    numpy arrays of pairs its 3 x 3 products were some eighty passes)."""
    M = np.empty((3, 3))  # M[i, j]: obstacle axis i against link axis j
    off = np.empty(3)  # the centres' offset along obstacle axis i
    for n in range(rot.shape[0]):
        ob, hl, hb = box_rot[box[n]], link_half[link[n]], box_half[box[n]]
        for i in range(3):
            off[i] = 0.0
            for a in range(3):
                off[i] += ob[a, i] * (centre[n, a] - box_centre[box[n], a])
            for j in range(3):
                M[i, j] = (
                    ob[0, i] * rot[n, 0, j] + ob[1, i] * rot[n, 1, j] + ob[2, i] * rot[n, 2, j]
                )
        gap = -np.inf
        for i in range(3):  # along obstacle axis i: the link's half-width is sum_j |M_ij| h_j
            width = abs(M[i, 0]) * hl[0] + abs(M[i, 1]) * hl[1] + abs(M[i, 2]) * hl[2]
            gap = max(gap, abs(off[i]) - hb[i] - width)
        for j in range(3):  # along link axis j
            width = abs(M[0, j]) * hb[0] + abs(M[1, j]) * hb[1] + abs(M[2, j]) * hb[2]
            along = abs(M[0, j] * off[0] + M[1, j] * off[1] + M[2, j] * off[2])
            gap = max(gap, along - hl[j] - width)
        out[n] = gap if gap > 0.0 else -np.inf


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
        # Links with rounded edges: their rounded parts' half extents and radii.
        self.rounded = np.array([i for i, b in enumerate(links) if b.core is not None], int)
        self.core = np.array([links[i].core for i in self.rounded]).reshape(-1, 3)
        self.rounding = np.array([links[i].radius for i in self.rounded])
        spheres = [p.bounding_sphere() for p in parts]
        self.center = np.array([c for c, _ in spheres]).reshape(-1, 3)
        self.outer = np.array([r for _, r in spheres])
        self.inner = np.array([_inner_radius(p) for p in parts])
        self.self_pairs = list(self_pairs)
        self.link_inner = np.min(self.link_half, axis=1)
        self.link_outer = np.linalg.norm(self.link_half, axis=1)
        if self.rounded.size:  # (plain boxes keep the vectorised radii's bits)
            self.link_inner[self.rounded] = [links[i].inner_radius for i in self.rounded]
            self.link_outer[self.rounded] = [links[i].bounding_radius for i in self.rounded]
        # Box obstacles also bracket from their own side: the signed distance from the box to a
        # link box's centre, less and no more than the link's bounding radius (a table's
        # bounding sphere is as wide as the table, which leaves its pairs undecided).
        self.boxes = np.array([i for i, p in enumerate(parts) if isinstance(p, Box)], int)
        boxes = [parts[i] for i in self.boxes]
        self.box_rot = np.array([b.rotation for b in boxes]).reshape(-1, 3, 3)
        self.box_centre = np.array([b.center for b in boxes]).reshape(-1, 3)
        self.box_half = np.array([0.5 * b.size for b in boxes]).reshape(-1, 3)
        self.tree = cKDTree(self.center) if len(parts) > TREE_FROM else None
        self.largest = float(self.outer.max(initial=0.0))
        self.pieces = [] if self.tree is None else [_pieces(half) for half in self.link_half]

    def __call__(self, frames: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds ``(k, P)`` on every pair's signed distance: the ``L * O``
        link-obstacle pairs (row-major), then half of each self-collision pair's distance.

        With ``s`` the exact signed distance from a link box to an obstacle's sphere centre,
        the obstacle lies within its bounding radius of that centre and contains a ball of its
        inner radius around it, so ``s - r_out <= distance <= s - r_in``. For a sphere obstacle
        both are the exact distance and GJK is not needed at all.
        """
        rot, centre = frames  # (k, L, 3, 3), (k, L, 3)
        k, n_links = centre.shape[:2]
        if self.tree is None:
            signed = _signed(
                rot.reshape(-1, 3, 3), centre.reshape(-1, 3), self.link_half, self.center[None]
            ).reshape(k, n_links, -1)
            if self.rounded.size:
                r = self.rounded
                parts = _signed(
                    rot[:, r].reshape(-1, 3, 3),
                    centre[:, r].reshape(-1, 3),
                    self.core,
                    self.center[None],
                ).reshape(k, r.size, -1)
                signed[:, r] = np.maximum(signed[:, r], parts - self.rounding[None, :, None])
            low, high = signed - self.outer, signed - self.inner  # (k, L, O)
            if self.boxes.size:
                # (k, L, B): each box obstacle to every link box's centre.
                own = _signed(
                    self.box_rot, self.box_centre, self.box_half, centre.reshape(1, -1, 3)
                )
                own = own.reshape(-1, k, n_links).transpose(1, 2, 0)
                box = self.boxes
                boxed = np.maximum(low[..., box], own - self.link_outer[:, None])  # (k, L, B)
                # The separating gap only where the pair may be near: farther pairs seldom decide
                # anything, and its 3 x 3 products cost about what the GJK calls it saves.
                near = np.nonzero(boxed < SEPARATING_BELOW)
                if near[0].size:
                    k_, l_, b_ = near
                    gap = self._separating_gap(rot[k_, l_], centre[k_, l_], l_, b_)
                    boxed[near] = np.maximum(boxed[near], gap)
                low[..., box] = boxed
                high[..., box] = np.minimum(high[..., box], own)
            lower = low.reshape(rot.shape[0], -1)
            upper = high.reshape(rot.shape[0], -1)
        else:
            lower, upper = self._nearest(rot, centre)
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

    def _separating_gap(
        self, rot: np.ndarray, centre: np.ndarray, link: np.ndarray, box: np.ndarray
    ) -> np.ndarray:
        """``(n,)``: the widest gap between link boxes ``link (n,)`` with rotations ``rot (n, 3,
        3)`` and centres ``centre (n, 3)`` and the box obstacles ``box (n,)`` (indices into the
        box obstacles) along the six face normals of the two boxes; where positive, a lower
        bound on their distance (the two shapes lie on either side of a slab that wide),
        elsewhere ``-inf``.

        The bound from the obstacle's bounding sphere ignores the box's shape (1.6 cm short of
        GJK's distance in the median for the pairs within 10 cm on scene (c)); along a face
        normal the gap is exact wherever the closest points lie on that face."""
        out = np.empty(rot.shape[0])
        _separating_rows(
            kernel_array(rot),
            kernel_array(centre),
            kernel_array(link, np.int64),
            kernel_array(box, np.int64),
            self.box_rot,
            self.box_centre,
            self.link_half,
            self.box_half,
            out,
        )
        return out

    def _link_signed(
        self, rot: np.ndarray, centre: np.ndarray, i: int, points: np.ndarray
    ) -> np.ndarray:
        """Link ``i``'s signed distance bound to points (as :func:`_signed`, ``rot (k, 3, 3)``,
        ``points`` ``(k or 1, N, 3)``): its box's, or the larger of its two parts' when its
        edges are rounded."""
        signed = _signed(rot, centre, self.link_half[i : i + 1], points)
        where = np.flatnonzero(self.rounded == i)
        if where.size:
            j = int(where[0])
            rounded = _signed(rot, centre, self.core[j : j + 1], points) - self.rounding[j]
            signed = np.maximum(signed, rounded)
        return signed

    def _nearest(self, rot: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The link-obstacle bounds ``(k, L * O)`` from each box's nearest obstacles: those of
        the pieces that cover it (a long box's centre says little about where its points are)."""
        assert self.tree is not None
        k, n_links = centre.shape[:2]
        n_parts = self.center.shape[0]
        near = min(NEAREST, n_parts)
        lower = np.empty((k, n_links, n_parts))
        upper = np.full((k, n_links, n_parts), np.inf)
        for i, (offsets, radius) in enumerate(self.pieces):
            # Piece centres in the world: (k, n, 3).
            where = centre[:, i, None, :] + np.einsum("kab,nb->kna", rot[:, i], offsets)
            gap, idx = self.tree.query(where.reshape(-1, 3), k=near)
            gap, idx = gap.reshape(k, -1), idx.reshape(k, -1)  # (k, n * near)
            signed = self._link_signed(rot[:, i], centre[:, i], i, self.center[idx])
            lo, hi = signed - self.outer[idx], signed - self.inner[idx]
            # Any other obstacle's centre is farther from each piece than its last neighbour.
            last = gap.reshape(k, -1, near)[..., -1]  # (k, n)
            rest = (last - radius).min(axis=1) - self.largest  # (k,)
            lower[:, i] = rest[:, None]
            np.put_along_axis(lower[:, i], idx, lo, axis=1)
            np.put_along_axis(upper[:, i], idx, hi, axis=1)
            # Where another obstacle might be the box's closest, all of them are bracketed.
            crowd = np.flatnonzero(rest <= hi.min(axis=1))
            if crowd.size:
                every = self._link_signed(rot[crowd, i], centre[crowd, i], i, self.center[None])
                lower[crowd, i] = every - self.outer
                upper[crowd, i] = every - self.inner
        return lower.reshape(k, -1), upper.reshape(k, -1)


def _pieces(half: np.ndarray) -> tuple[np.ndarray, float]:
    """Centres ``(n, 3)`` (box frame) and the common radius of boxes of at most :data:`PIECE`
    half-extent along each axis that tile a box of half extents ``half``."""
    count = np.maximum(np.ceil(half / PIECE), 1).astype(int)
    step = half / count  # each piece's half extents
    axes = [(-h + s * (2 * np.arange(n) + 1)) for h, s, n in zip(half, step, count, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return grid, float(np.linalg.norm(step))
