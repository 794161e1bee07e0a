"""The local size along an outline network's chains (:mod:`freemesh.geom.resample`'s first half):
samples along every chain, the local feature size where the outline comes close to itself,
the size for the path's curvature, and their grading.

Conventions are :mod:`freemesh.geom.resample`'s: points are ``float64`` ``(x, y)`` in y-up axes,
and a chain is a path of the network between two kept points (a loop: from its anchor back to
it), its direction the one it is given in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from freemesh.geom.discretise import Sizing

#: The local size grows by at most this much per unit distance from where it is smallest.
GRADING = 0.5

#: Samples of the local size per size along the path, ...
SAMPLES_PER_SIZE = 4
#: ... and no more than this many samples in all (the spacing grows for longer outlines).
MAX_SAMPLES = 200_000

#: A point of the boundary is "across" from a sample (its distance a local feature size) when
#: the path between them, along the samples, is more than this many times their distance.
ACROSS = 2.0

@dataclass
class Chain:
    """A path of the network between two kept points (a loop: from its anchor back to it)."""

    ids: np.ndarray  # network point indices, m + 1 of them (a loop repeats its first at the end)
    xy: np.ndarray  # their coordinates
    s: np.ndarray  # arc length at each point
    owners: list[int] = field(default_factory=list)
    kept: np.ndarray | None = None  # sorted indices into ids of the kept points (ends included)
    samples: np.ndarray | None = None  # arc lengths of the samples (0 and the length included)
    sample_ids: np.ndarray | None = None  # their global sample numbers
    h: np.ndarray | None = None  # the local size at each sample
    integral: np.ndarray | None = None  # cumulative integral of ds / h at each sample

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def at(self, t: np.ndarray) -> np.ndarray:
        """Points of the given polyline at arc lengths ``t`` (clipped to the chain): each on one
        of its segments, ``a + u (b - a)`` with ``0 <= u <= 1``; given points exactly."""
        t = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.length)
        j = np.clip(np.searchsorted(self.s, t, side="right") - 1, 0, len(self.s) - 2)
        span = self.s[j + 1] - self.s[j]
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.where(span > 0.0, (t - self.s[j]) / span, 0.0)
        u = np.clip(u, 0.0, 1.0)
        out = self.xy[j] + u[:, None] * (self.xy[j + 1] - self.xy[j])
        exact = u == 0.0  # a given point: its own coordinates, not a rounded sum
        out[exact] = self.xy[j[exact]]
        return out


def turns(at: np.ndarray, before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """The turn, in degrees in [0, 180], from the direction ``before -> at`` to ``at -> after``
    (0 where either is degenerate)."""
    u, v = at - before, after - at
    cross = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    dot = (u * v).sum(axis=-1)
    return np.degrees(np.abs(np.arctan2(cross, dot)))


# ---------------------------------------------------------------------------------------------
# Samples and the local size


def sample(chains: list[Chain], spacing: float) -> None:
    """Samples along every chain at about ``spacing`` (both ends included); a chain's end
    shares its sample number with every other chain ending at the same point."""
    shared: dict[int, int] = {}
    count = 0
    for c in chains:
        for end in (int(c.ids[0]), int(c.ids[-1])):
            if end not in shared:
                shared[end] = count
                count += 1
    for c in chains:
        k = max(1, math.ceil(c.length / spacing))
        c.samples = np.linspace(0.0, c.length, k + 1)
        inner = np.arange(count, count + k - 1)
        count += k - 1
        c.sample_ids = np.concatenate(([shared[int(c.ids[0])]], inner, [shared[int(c.ids[-1])]]))


def sample_points(chains: list[Chain]) -> np.ndarray:
    n = 1 + max(int(c.sample_ids.max()) for c in chains)
    out = np.zeros((n, 2))
    for c in chains:
        out[c.sample_ids] = c.at(c.samples)
    return out


def feature_sizes(
    chains: list[Chain], uses: list[list[list[tuple[int, bool]]]], reach: float
) -> np.ndarray:
    """Per sample, the local feature size below ``reach`` (``inf`` where there is none): the
    distance to the nearest sample of the same part's boundary that is on another of its rings,
    or more than :data:`ACROSS` times as far along the ring (the samples' own polyline, so that
    wiggles smaller than their spacing do not count) as it is in a straight line, and across
    the part itself (the midpoint of the two inside it: a neck, a thin wedge or spike, a hole
    near the outer ring; not a narrow bay or inlet of what is outside, whose two sides are
    meshed apart, nor the two sides of a thin hole)."""
    import shapely

    xy = sample_points(chains)
    out = np.full(len(xy), np.inf)
    for part in uses:
        ids, ring, along, ring_length, given = [], [], [], [], []
        for k, ring_uses in enumerate(part):
            seq, pts = [], []
            for c, forward in ring_uses:
                s = chains[c].sample_ids if forward else chains[c].sample_ids[::-1]
                seq.append(s[:-1])  # the last is the next chain's first
                pts.append((chains[c].xy if forward else chains[c].xy[::-1])[:-1])
            given.append(np.concatenate(pts))
            seq = np.concatenate(seq)
            step = np.linalg.norm(np.roll(xy[seq], -1, axis=0) - xy[seq], axis=1)
            ids.append(seq)
            ring.append(np.full(len(seq), k))
            along.append(np.concatenate(([0.0], np.cumsum(step[:-1]))))
            ring_length.append(np.full(len(seq), step.sum()))
        ids, ring = np.concatenate(ids), np.concatenate(ring)
        along, ring_length = np.concatenate(along), np.concatenate(ring_length)
        pts = xy[ids]
        tree = shapely.STRtree(shapely.points(pts))
        i, j = tree.query(shapely.points(pts), predicate="dwithin", distance=reach)
        keep = i != j
        i, j = i[keep], j[keep]
        d = np.linalg.norm(pts[i] - pts[j], axis=1)
        gap = np.abs(along[i] - along[j])
        path = np.where(ring[i] == ring[j], np.minimum(gap, ring_length[i] - gap), np.inf)
        across = path > ACROSS * d
        i, j, d = i[across], j[across], d[across]
        if len(i):
            shape = shapely.Polygon(given[0], given[1:])
            shapely.prepare(shape)
            mid = 0.5 * (pts[i] + pts[j])
            inside = shapely.contains_xy(shape, mid[:, 0], mid[:, 1])
            np.minimum.at(out, ids[i[inside]], d[inside])
    return out


def local_sizes(chains: list[Chain], sizing: Sizing, lfs: np.ndarray) -> np.ndarray:
    """Per sample: the size for the path's curvature (:meth:`Sizing.local`), the chords'
    direction measured over a size either side (so that noise smaller than it averages out),
    not past a kept point, and no more than the local feature size, within the smallest
    size."""
    reach = sizing.straight
    curvature = np.zeros(len(lfs))
    for c in chains:
        kept_s = c.s[c.kept]
        t = c.samples
        j = np.clip(np.searchsorted(kept_s, t, side="right") - 1, 0, len(kept_s) - 2)
        lo, hi = kept_s[j], kept_s[j + 1]
        r = np.minimum(reach, (hi - lo) / 3.0)
        back, ahead = np.maximum(lo, t - r), np.minimum(hi, t + r)
        turn = np.radians(turns(c.at(t), c.at(back), c.at(ahead)))
        span = 0.5 * (ahead - back)
        ok = (t - back >= 0.5 * r) & (ahead - t >= 0.5 * r) & (span > 0)
        k = np.full(len(t), np.nan)
        k[ok] = turn[ok] / span[ok]
        if ok.any():  # next to a kept point: the curvature of the nearest sample measured
            near = np.flatnonzero(ok)
            pick = near[np.clip(np.searchsorted(near, np.arange(len(t))), 0, len(near) - 1)]
            prev = near[np.clip(np.searchsorted(near, np.arange(len(t))) - 1, 0, len(near) - 1)]
            use = np.where(np.abs(prev - np.arange(len(t))) < np.abs(pick - np.arange(len(t))),
                           prev, pick)  # fmt: skip
            k = np.where(ok, k, k[use])
        else:
            k = np.zeros(len(t))
        np.maximum.at(curvature, c.sample_ids, k)
    low = min(sizing.low, sizing.high)
    return np.maximum(low, np.minimum(sizing.local(curvature), lfs))


def graded(chains: list[Chain], h: np.ndarray, reach: float) -> None:
    """``h`` (per sample, in place) no more than ``h_j + GRADING * d_ij`` for every sample
    ``j`` within ``reach`` (and so, through chains of them, everywhere)."""
    import shapely

    xy = sample_points(chains)
    tree = shapely.STRtree(shapely.points(xy))
    i, j = tree.query(shapely.points(xy), predicate="dwithin", distance=reach)
    keep = i != j
    i, j = i[keep], j[keep]
    d = GRADING * np.linalg.norm(xy[i] - xy[j], axis=1)
    for _ in range(200):
        bound = h.copy()
        np.minimum.at(bound, i, h[j] + d)
        if np.array_equal(bound, h):
            return
        h[:] = bound
