"""The narrow phase: GJK distances (coal) of the pairs the broad phase could not decide.

Every GJK call starts from coal's default guess, so each distance is a function of its
configuration alone. Warm starts from the pair's previous solution (mostly the neighbouring
sample of the same trajectory) saved fewer GJK iterations than keeping the guess up to date
cost through the bindings: on scene (c)'s swarm calls 6.3 us a call with them, 5.1 us without
(4.4 us with each pose set in one call).

A link box with rounded edges (:class:`~hybridplan.LinkBox` with a radius) is the intersection
of its box and its rounded box: its pairs report the larger of the two distances, a lower bound
of the intersection's distance and equal to it wherever the box's closest point lies inside the
rounded box (flat faces) or the rounded box's inside the box. (Testing the box's closest point
first, to skip the second call, was slower: 9.7 / 11.1 s against 8.3 / 9.4 s on the Panda.)
"""

from __future__ import annotations

from collections.abc import Sequence

import coal
import numpy as np

from ..robot import LinkBox
from .depth import AGREE, penetration
from .shapes import ConvexObstacle

# Every call of distances(): coal's default tolerances and first guess (read, never written).
_REQUEST = coal.DistanceRequest()
# Witness points feed the refinement's distance gradients: GJK to 1e-10 m instead of the default
# 1e-6 m (curved shapes such as cylinders otherwise give gradients noisy to ~1e-4), EPA to 1e-8 m
# (at 1e-9 and below coal 3.0.3's EPA fails on some shallow box-cylinder penetrations and
# returns -DBL_MAX).
_PRECISE = coal.DistanceRequest()
_PRECISE.gjk_tolerance = 1e-10
_PRECISE.epa_tolerance = 1e-8
_IMPLAUSIBLE = 1e6  # m: no distance between a robot and its workspace comes near


def coal_transform(pose: np.ndarray) -> coal.Transform3s:
    """A coal transform of a ``(4, 4)`` pose."""
    tf = coal.Transform3s()
    tf.setRotation(np.ascontiguousarray(pose[:3, :3]))
    tf.setTranslation(np.ascontiguousarray(pose[:3, 3]))
    return tf


class NarrowPhase:
    """coal's distance functors for every link-obstacle pair and self-collision pair (index
    pairs into ``links``)."""

    def __init__(
        self,
        links: Sequence[LinkBox],
        parts: Sequence[ConvexObstacle],
        self_pairs: Sequence[tuple[int, int]],
    ) -> None:
        self.link_names = [b.name for b in links]
        self._links = list(links)
        self._parts = list(parts)
        self.n_links, self.n_parts = len(links), len(parts)
        self.self_pairs = list(self_pairs)
        self._obs_tf = [coal_transform(p.pose()) for p in parts]
        # ComputeDistance keeps raw pointers to the shapes: hold them for the object's lifetime.
        self._link_geoms = [b.coal_geometry() for b in links]
        self._obs_geoms = [p.coal_geometry() for p in parts]
        self._pairs = [
            [coal.ComputeDistance(lg, og) for og in self._obs_geoms] for lg in self._link_geoms
        ]
        # The rounded parts of links with rounded edges, and their functors.
        self._round_geoms = [b.rounded_geometry() for b in links]
        self._round_pairs = [
            None if rg is None else [coal.ComputeDistance(rg, og) for og in self._obs_geoms]
            for rg in self._round_geoms
        ]
        # Per link-obstacle pair index (link * parts + part), for the loop of distances(), one
        # list lookup per call: the pair's functor, the obstacle's transform and the functor of
        # the link's rounded part (None without one).
        self._by_pair = [
            (pairs[o], self._obs_tf[o], None if rounded is None else rounded[o])
            for pairs, rounded in zip(self._pairs, self._round_pairs)
            for o in range(self.n_parts)
        ]
        self._self_compute = [
            coal.ComputeDistance(self._link_geoms[a], self._link_geoms[b])
            for a, b in self.self_pairs
        ]

    def distances(
        self,
        frames: tuple[np.ndarray, np.ndarray],
        bounds: tuple[np.ndarray, np.ndarray],
        cap: np.ndarray,
        closest_only: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance of every pair ``(k, L, O)``, exact where it can be below ``cap (k,)``
        and (with ``closest_only``) where the pair can be the closest of its configuration.

        Elsewhere the pair's lower bound stands: the minimum over pairs is exact when it is below
        ``cap``, and a valid lower bound otherwise. ``frames`` are the link boxes' rotations and
        centres (:func:`.kinematics.link_frames`), ``bounds`` their :class:`.broadphase.PairBounds`.
        Also returns the GJK calls per configuration.
        """
        k = frames[1].shape[0]
        lower, upper = bounds
        if lower.shape[1] == 0:
            return lower, np.zeros(k, int)
        limit = np.minimum(upper.min(axis=1), cap) if closest_only else cap
        # GJK only where the bounds leave the pair undecided (and it could be the closest).
        rows, pairs = np.nonzero((lower <= limit[:, None]) & (upper > lower))
        value = lower.copy()
        res = coal.DistanceResult()
        n_obs = self.n_parts
        n_link_obs = self.n_links * n_obs
        rot, centre = frames
        # One transform per link box, set in place: building a coal transform from numpy costs
        # as much as the GJK solve itself (2.2 against 1.4 us measured), setting one (rotation
        # and translation in one call) a quarter of that.
        pose, pose_b = coal.Transform3s(), coal.Transform3s()
        # Link-obstacle pairs first, then self-collision pairs. The frames of the link-obstacle
        # calls are gathered in one step and the distances written back in one (per call,
        # numpy's indexing cost a fifth of the loop).
        obstacle = pairs < n_link_obs
        at, which = rows[obstacle], pairs[obstacle]
        link = which // n_obs
        got = []
        # Methods bound once, per-pair objects in one list: with both, the loop's own time on
        # scene (c) fell from 1.66 to 1.51 s (profiled).
        set_transform, clear = pose.setTransform, res.clear
        by_pair = self._by_pair
        for R, c, p, lim in zip(
            rot[at, link], centre[at, link], which.tolist(), limit[at].tolist(), strict=True
        ):
            compute, placed, rounded = by_pair[p]
            clear()
            set_transform(R, c)
            d = compute(pose, placed, _REQUEST, res)
            if rounded is not None and d < lim:
                # A link box with rounded edges: the larger of its two parts' distances, asked
                # for only below the call's limit (above it the pair is not the closest, and
                # the box's distance stands as a lower bound).
                clear()
                d = max(d, rounded(pose, placed, _REQUEST, res))
            got.append(d)
        value[at, which] = got
        selfs = ~obstacle
        for i, p in zip(rows[selfs].tolist(), pairs[selfs].tolist(), strict=True):
            s = p - n_link_obs
            res.clear()
            a, b = self.self_pairs[s]
            pose.setTransform(rot[i, a], centre[i, a])
            pose_b.setTransform(rot[i, b], centre[i, b])
            value[i, p] = 0.5 * self._self_compute[s](pose, pose_b, _REQUEST, res)
        return value, np.bincount(rows, minlength=k)

    def precise(
        self, frames: tuple[np.ndarray, np.ndarray], i: int, b: int, o: int
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """Distance, witness points on the link and the obstacle, and the normal of one pair,
        from a precise GJK solve (for a link box with rounded edges, of whichever part is
        farther from the obstacle, as :meth:`distances` reports).

        A penetration depth from EPA is checked against the overlaps of the two shapes along
        EPA's normal and many other directions, each of which bounds the depth from above
        (:func:`.depth.penetration`): where EPA disagrees with the least of them, or fails, that
        least overlap is the depth."""
        rot, centre = frames[0][i, b], frames[1][i, b]
        link = self._links[b]
        box = self._precise_part(rot, centre, self._pairs[b][o], o, link.half_extents, 0.0)
        rounded = self._round_pairs[b]
        if rounded is None:
            return box
        assert link.core is not None
        other = self._precise_part(rot, centre, rounded[o], o, link.core, link.radius)
        return other if other[0] > box[0] else box

    def _precise_part(
        self,
        rot: np.ndarray,
        centre: np.ndarray,
        compute: coal.ComputeDistance,
        o: int,
        half: np.ndarray,
        rounding: float,
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`precise` for one part of the link: the box ``half`` rounded by ``rounding``."""
        pose = coal.Transform3s(rot, centre)
        res = coal.DistanceResult()
        d = compute(pose, self._obs_tf[o], _PRECISE, res)
        if not abs(d) < _IMPLAUSIBLE:
            # A failed solve (coal reports -DBL_MAX): the default tolerances instead.
            res.clear()
            d = compute(pose, self._obs_tf[o], coal.DistanceRequest(), res)
        if 0.0 <= d < _IMPLAUSIBLE:  # apart: GJK's distance
            return float(d), res.getNearestPoint1(), res.getNearestPoint2(), res.normal
        guesses = [np.asarray(res.normal, dtype=float)] if abs(d) < _IMPLAUSIBLE else []
        depth, deep_link, deep_part, normal = penetration(
            rot, centre, half, self._parts[o], guesses, rounding
        )
        if guesses and abs(-d - depth) <= AGREE * max(1.0, depth):
            # EPA agrees with the least overlap of the shapes: its contact features stand.
            return float(d), res.getNearestPoint1(), res.getNearestPoint2(), res.normal
        return -depth, deep_link, deep_part, normal
