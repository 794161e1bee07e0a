"""Boundaries discretised at a target size: segment counts per curve, corners kept.

A polygon's rings are ``(n, 2)`` arrays of its given points, either orientation (the order is
kept; the closing edge is implicit, as in :mod:`freemesh.geom.planar`). With a :class:`Sizing`
the outline is resampled along its own path (:mod:`freemesh.geom.resample`): only corners (a
turn of more than :attr:`Sizing.feature_angle`) and points where regions meet stay nodes.
With a plain size, or ``keep_points``, every given point is a corner and every edge from one
to the next is split evenly into ``round(length / size)`` segments (at least one). Since an
all-quad mesh needs an even number of boundary edges in all, when the total is odd one curve
gets one segment more: the one whose segments then stay closest to ``size`` (by the ratio of
lengths), so no segment is ever split alone.

Bounds before work (CONTRACTS.md): every reader estimates the mesh from its geometry's area, its
curves' lengths and curvatures at the size (:func:`estimated_elements`) and refuses a size that
implies more than :data:`MAX_ELEMENTS` elements or :data:`MAX_BOUNDARY_SEGMENTS` boundary
segments (:func:`check_estimate`) before it cuts any curve into segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from freemesh.errors import DomainError

#: More elements than this from a target size is refused (CONTRACTS.md: ``--size`` implying
#: more than 10^6 elements).
MAX_ELEMENTS = 1_000_000

#: More boundary segments than this from a target size is refused, whatever the area: loading
#: and validating a boundary of this many points takes about 25 s here, and a thin strip has
#: few elements but one boundary segment per ``size`` of its length.
MAX_BOUNDARY_SEGMENTS = 500_000


#: A curve gets at least this many segments per full turn of its tangent (each chord then
#: strays from its arc by under 3.5 % of the radius, r (1 - cos 15 deg)), unless they would
#: be shorter than the smallest size.
SEGMENTS_PER_TURN = 12


#: A polygon's point is a corner where its outline turns by more than this, in degrees.
FEATURE_ANGLE = 30.0

#: Points and edges of different rings (regions) closer than this fraction of the bounding-box
#: diagonal of all of them are snapped together.
SNAP = 1e-6


@dataclass(frozen=True)
class Snapping:
    """How the outlines of regions are joined, with or without a size: vertices and edges of
    different rings closer than ``snap`` times the bounding-box diagonal of all of them become
    one (:func:`freemesh.geom.regions.conforming_regions`). Without a size a bare
    ``Snapping`` is what the command line passes for ``--snap``; :class:`Sizing` carries it
    too."""

    snap: float = field(default=SNAP, kw_only=True)


@dataclass(frozen=True)
class Sizing(Snapping):
    """A target size with bounds for curved boundaries: a curve of curvature ``k`` gets
    segments of ``min(size, 2 pi / (SEGMENTS_PER_TURN k))``, kept within ``[size_min,
    size_max]`` (defaults ``size / 8`` and ``size``; ``size_max`` below ``size`` caps it).

    A polygon's given points (not CAD or DXF curves) are resampled along their own path
    (:mod:`freemesh.geom.resample`): a point stays a node where the outline turns by more than
    ``feature_angle`` degrees or where regions meet; ``keep_points`` keeps every given point
    as a node, each edge split evenly at the size."""

    size: float
    size_min: float | None = None
    size_max: float | None = None
    feature_angle: float = FEATURE_ANGLE
    keep_points: bool = False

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
        with np.errstate(divide="ignore", over="ignore"):  # k = 0 or subnormal: no bound
            turn = np.where(k > 0, 2.0 * np.pi / (SEGMENTS_PER_TURN * k), np.inf)
        return np.clip(np.minimum(self.size, turn), min(self.low, self.high), self.high)


def as_sizing(size: float | Sizing) -> Sizing:
    """``size`` as a :class:`Sizing` (a plain number: no bounds)."""
    return size if isinstance(size, Sizing) else Sizing(float(size))


def estimated_segments(
    lengths: np.ndarray,
    sizing: Sizing,
    curvature: np.ndarray | None = None,
    minimum: np.ndarray | None = None,
) -> float:
    """About how many boundary segments :func:`curve_counts` will give curves of these lengths
    and (largest) curvatures: ``L / h`` at each curve's local size, at least ``minimum``
    (1 by default), summed as a float, so that no size, however small, overflows it."""
    lengths = np.asarray(lengths, dtype=np.float64)
    k = np.zeros(len(lengths)) if curvature is None else np.asarray(curvature, dtype=np.float64)
    low = np.ones(len(lengths)) if minimum is None else np.asarray(minimum, dtype=np.float64)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        return float(np.maximum(low, lengths / sizing.local(k)).sum())


def estimated_elements(
    area: float,
    lengths: np.ndarray,
    sizing: Sizing,
    curvature: np.ndarray | None = None,
    minimum: np.ndarray | None = None,
) -> float:
    """About how many quads a domain of ``area`` bounded by curves of these ``lengths`` and
    (largest) ``curvature`` gets at ``sizing``: ``area / h^2`` at the straight size ``h`` (the
    interior), plus one per boundary segment (:func:`estimated_segments`), since elements shrink
    to the boundary's spacing next to a finely cut curve and a strip thinner than ``h`` is one
    row of elements along its boundary. A float: ``inf`` (not an error) when it overflows."""
    h = sizing.straight
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        interior = float(np.float64(area) / np.float64(h) / np.float64(h))
    return interior + estimated_segments(lengths, sizing, curvature, minimum)


def check_estimate(
    what: str,
    area: float,
    lengths: np.ndarray,
    sizing: Sizing,
    curvature: np.ndarray | None = None,
    minimum: np.ndarray | None = None,
) -> None:
    """Refuse, in one line naming ``what`` (e.g. ``"'part.dxf'"``) and the estimate, a sizing that
    implies more than :data:`MAX_ELEMENTS` elements or :data:`MAX_BOUNDARY_SEGMENTS` boundary
    segments (:func:`estimated_elements`); a geometry whose area or lengths are not finite
    numbers is refused too, as nothing can be estimated from it."""
    lengths = np.asarray(lengths, dtype=np.float64)
    if not math.isfinite(area) or not np.isfinite(lengths).all():
        raise DomainError(f"{what} has no finite area and boundary length (coordinates too large?)")
    flag = _flag(sizing)
    segments = estimated_segments(lengths, sizing, curvature, minimum)
    elements = estimated_elements(area, lengths, sizing, curvature, minimum)
    if not elements <= MAX_ELEMENTS:
        raise DomainError(
            f"{flag} asks for {_about(elements)} elements on {what} (area {area:.4g}, "
            f"boundary length {lengths.sum():.4g}); more than {MAX_ELEMENTS:,} is refused"
        )
    if not segments <= MAX_BOUNDARY_SEGMENTS:
        raise DomainError(
            f"{flag} asks for {_about(segments)} boundary segments on {what} (boundary "
            f"length {lengths.sum():.4g}); more than {MAX_BOUNDARY_SEGMENTS:,} is refused"
        )


def check_spacing(what: str, area: float, lengths: np.ndarray) -> None:
    """Refuse to mesh a boundary whose own spacing implies more than :data:`MAX_ELEMENTS`
    elements: ``area / h^2`` at its median segment length ``h``, plus one per segment (the
    estimate of :func:`estimated_elements` when the points given are the nodes). A dense
    outline (a scanned contour, a GIS coastline) is valid, but meshing it point for point would
    never end: the message asks for a size."""
    lengths = np.asarray(lengths, dtype=np.float64)
    h = float(np.median(lengths)) if len(lengths) else 0.0
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        elements = float(np.float64(area) / np.float64(h) / np.float64(h)) + len(lengths)
    if not elements <= MAX_ELEMENTS:
        raise DomainError(
            f"the boundary of {what} keeps its {len(lengths):,} points as nodes, a median "
            f"segment of {h:.4g}, which asks for {_about(elements)} elements (area "
            f"{area:.4g}); more than {MAX_ELEMENTS:,} is refused: give an element size with "
            "--size"
        )


def _flag(sizing: Sizing) -> str:
    """The options as the command line spells them: ``--size H``, ``--size-max`` when it is
    below (it is then the straight size), ``--size-min`` when given."""
    text = f"--size {sizing.size:g}"
    if sizing.high < sizing.size:
        text += f" --size-max {sizing.high:g}"
    if sizing.size_min is not None:
        text += f" --size-min {sizing.size_min:g}"
    return text


def _about(x: float) -> str:
    return f"about {x:.3g}" if math.isfinite(x) else "more than 1e+308"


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
    ``|log(L / (n + 1) / size)|``: the curve to lengthen by one is the cheapest (a curve of
    length 0 costs ``inf``: never chosen)."""
    with np.errstate(divide="ignore"):
        return np.abs(np.log(np.asarray(lengths, dtype=np.float64) / (counts + 1) / size))


def discretise_polygon(rings: list[np.ndarray], size: float | Sizing) -> list[np.ndarray]:
    """The rings at about ``size``, the total number of segments even. A plain number (or a
    :class:`Sizing` with ``keep_points``): every given point stays, every edge split evenly,
    each ring's order and first point kept. A :class:`Sizing`: resampled along the path
    (:func:`freemesh.geom.resample.resample_rings`), each ring's direction kept."""
    if isinstance(size, Sizing):
        if not size.keep_points:
            from freemesh.geom.resample import resample_rings

            return resample_rings(rings, size)
        size = size.straight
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


#: Without a size, boundary segments whose lengths differ by more than this factor get a
#: warning that suggests one: every point is then a node, and elements follow the spacing.
SPACING_RATIO = 4.0

#: The suggested size makes about this many quads at most, and this many at least ...
SUGGESTED_MOST, SUGGESTED_FEWEST = 20_000, 200


def nice_number(x: float) -> float:
    """``x`` rounded to the nearest (in ratio) of 1, 2, 2.5 and 5 times a power of ten."""
    if not (math.isfinite(x) and x > 0.0):
        return x
    k = math.floor(math.log10(x))
    steps = [m * 10.0**e for e in (k, k + 1) for m in (1.0, 2.0, 2.5, 5.0)]
    return float(min(steps, key=lambda v: abs(math.log(v / x))))


def suggested_size(area: float, lengths: np.ndarray) -> float:
    """A size for a boundary of these segment lengths around ``area``: its median segment (the
    spacing its points give), held between the sizes that make :data:`SUGGESTED_MOST` and
    :data:`SUGGESTED_FEWEST` quads (``sqrt(area / N)``), rounded to a nice number; NaN for a
    boundary of no finite area or length."""
    lengths = np.asarray(lengths, dtype=np.float64)
    if not len(lengths) or not (math.isfinite(area) and area > 0.0):
        return math.nan
    with np.errstate(all="ignore"):
        h = float(np.median(lengths))
        lo, hi = math.sqrt(area / SUGGESTED_MOST), math.sqrt(area / SUGGESTED_FEWEST)
    return nice_number(min(max(h, lo), hi))


def spacing_warning(what: str, area: float, lengths: np.ndarray) -> str | None:
    """Without a size: a warning when the segments differ by more than :data:`SPACING_RATIO`
    (every point is a node, so the mesh's elements follow that uneven spacing), naming
    ``--size`` and :func:`suggested_size`; None otherwise."""
    lengths = np.asarray(lengths, dtype=np.float64)
    if not len(lengths):
        return None
    lo, hi = float(lengths.min()), float(lengths.max())
    if not (lo > 0.0 and hi / lo > SPACING_RATIO):
        return None
    h = suggested_size(area, lengths)
    if not math.isfinite(h):
        return None
    return (
        f"{what}: boundary segments from {lo:.3g} to {hi:.3g} long (more than "
        f"{SPACING_RATIO:g}x apart) are all kept as nodes; give an element size to resample "
        f"the outline, e.g. --size {h:g} (about {_count(area / h / h)} quads)"
    )


def _count(x: float) -> str:
    return f"{x:,.0f}" if x < 1e6 else f"{x:.3g}"
