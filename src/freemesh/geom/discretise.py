"""Boundaries discretised at a target size: segment counts per curve, corners kept.

A polygon's rings are lists of corners (``(n, 2)`` arrays, either orientation; the order is
kept). Every edge from one corner to the next is split evenly into ``round(length / size)``
segments (at least one), and since an all-quad mesh needs an even number of boundary edges in
all, when the total is odd one curve gets one segment more: the one whose segments then stay
closest to ``size`` (by the ratio of lengths), so no segment is ever split alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: More boundary elements than this from a target size is refused (CONTRACTS.md: ``--size``
#: implying more than 10^6 elements).
MAX_ELEMENTS = 1_000_000


#: A curve gets at least this many segments per full turn of its tangent (each chord then
#: strays from its arc by under 3.5 % of the radius, r (1 - cos 15 deg)), unless they would
#: be shorter than the smallest size.
SEGMENTS_PER_TURN = 12


@dataclass(frozen=True)
class Sizing:
    """A target size with bounds for curved boundaries: a curve of curvature ``k`` gets
    segments of ``min(size, 2 pi / (SEGMENTS_PER_TURN k))``, kept within ``[size_min,
    size_max]`` (defaults ``size / 8`` and ``size``; ``size_max`` below ``size`` caps it)."""

    size: float
    size_min: float | None = None
    size_max: float | None = None

    @property
    def low(self) -> float:
        return self.size / 8.0 if self.size_min is None else self.size_min

    @property
    def high(self) -> float:
        return self.size if self.size_max is None else self.size_max

    @property
    def straight(self) -> float:
        """The segment length on a straight curve."""
        return min(self.size, self.high)

    def local(self, curvature: np.ndarray) -> np.ndarray:
        """Segment lengths on curves of the given (largest) curvatures."""
        k = np.abs(np.asarray(curvature, dtype=np.float64))
        with np.errstate(divide="ignore"):
            turn = np.where(k > 0, 2.0 * np.pi / (SEGMENTS_PER_TURN * k), np.inf)
        return np.clip(np.minimum(self.size, turn), min(self.low, self.high), self.high)


def as_sizing(size: float | Sizing) -> Sizing:
    return size if isinstance(size, Sizing) else Sizing(float(size))


def curve_counts(
    lengths: np.ndarray, curvature: np.ndarray, sizing: Sizing, minimum: np.ndarray | None = None
) -> np.ndarray:
    """Segments per curve before the parity fix: ``round(L / h)`` at the curve's local size
    (:meth:`Sizing.local`), at least ``minimum`` (1 by default)."""
    lengths = np.asarray(lengths, dtype=np.float64)
    low = np.ones(len(lengths), dtype=np.int64) if minimum is None else np.asarray(minimum)
    return np.maximum(low, np.rint(lengths / sizing.local(curvature)).astype(np.int64))


def segment_counts(
    lengths: np.ndarray, size: float, minimum: np.ndarray | None = None
) -> np.ndarray:
    """Segments per curve of the given lengths: ``round(length / size)``, at least ``minimum``
    (1 by default), the total made even by one more segment on the curve it suits best."""
    counts = curve_counts(lengths, np.zeros(len(lengths)), Sizing(size), minimum)
    return made_even(counts, np.asarray(lengths, dtype=np.float64), size)


def made_even(counts: np.ndarray, lengths: np.ndarray, size: float | np.ndarray) -> np.ndarray:
    """``counts`` with one more segment on the curve it suits best when the total is odd
    (``size``: the curves' target segment lengths, one or one per curve)."""
    counts = np.array(counts, dtype=np.int64)
    if counts.sum() % 2:
        counts[int(np.argmin(extra_segment_cost(lengths, counts, size)))] += 1
    return counts


def extra_segment_cost(
    lengths: np.ndarray, counts: np.ndarray, size: float | np.ndarray
) -> np.ndarray:
    """How far from ``size`` each curve's segments would be with one segment more,
    ``|log(L / (n + 1) / size)|``: the curve to lengthen by one is the cheapest."""
    return np.abs(np.log(np.asarray(lengths, dtype=np.float64) / (counts + 1) / size))


def discretise_polygon(rings: list[np.ndarray], size: float) -> list[np.ndarray]:
    """Every ring's edges split into segments of about ``size``; the corners stay points, the
    ring's order and first point are kept. The total number of segments is even."""
    if not size > 0.0 or not np.isfinite(size):
        raise ValueError(f"the size must be a positive number, not {size!r}")
    rings = [np.asarray(r, dtype=np.float64) for r in rings]
    edges = [np.roll(r, -1, axis=0) - r for r in rings]
    lengths = np.concatenate([np.linalg.norm(e, axis=1) for e in edges])
    counts = segment_counts(lengths, size)
    out, at = [], 0
    for ring, edge in zip(rings, edges, strict=True):
        pts = []
        for i in range(len(ring)):
            t = np.arange(counts[at + i])[:, None] / counts[at + i]
            pts.append(ring[i] + t * edge[i])
        at += len(ring)
        out.append(np.concatenate(pts))
    return out


def expected_elements(area: float, size: float) -> float:
    """About how many quads of side ``size`` fill ``area``."""
    return area / (size * size)
