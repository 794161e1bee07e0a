"""Domains: cleaning, validating and orienting the boundary to be meshed.

A :class:`Domain` is an outer ring, counter-clockwise, and zero or more holes, clockwise, all in
y-up axes (see :mod:`freemesh.geom.planar`). Every point given in the input is kept exactly; the
only points the loader may add are the midpoint of the longest segment when the total number of
boundary edges is odd (a quad mesh needs an even count), and it drops only consecutive duplicate
points and the interior points of a cut line that joins a hole to the outer ring.

:func:`parse_domain` takes the two JSON forms of CONTRACTS.md, decoded: the paper authors'
point list ``[[x, y], ...]`` and the native object ``{"name": ..., "outer": [...], "holes":
[[...], ...]}``; files are read by :mod:`freemesh.io.domain_files`.

Limits, refused in one line before any work that grows faster than the input:
:data:`MAX_BOUNDARY_POINTS` points in all (outer ring and holes together), and coordinates of
magnitude at most :data:`MAX_COORDINATE`, so that every squared length, cross product and area
computed from them is a finite float64, and rings at least :data:`MIN_EXTENT` across, so that
they do not underflow to zero. Validation (self-intersection, holes crossing, touching,
outside or nested) costs O(n log^2 n) (:mod:`freemesh.geom.ring_checks`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from freemesh.errors import DomainError
from freemesh.geom import planar, ring_checks

OddBoundary = Literal["split", "error", "keep"]

#: Consecutive points closer than this fraction of the bounding-box diagonal are duplicates.
DUPLICATE_TOLERANCE = 1e-5

#: The most boundary points a domain may have, over all its rings: the plane sweep of the
#: validity check takes about 30 s on the worst outline of this many (a star of random spikes).
MAX_BOUNDARY_POINTS = 500_000

#: The largest coordinate magnitude accepted: differences are then at most 2e150, their
#: products (squared lengths, cross products) at most 8e300, and a shoelace sum over
#: :data:`MAX_BOUNDARY_POINTS` points stays below float64's 1.8e308.
MAX_COORDINATE = 1e150

#: The smallest extent (width or height, the larger) a ring may span: below it squared
#: lengths underflow to zero and every ring would read as a point.
MIN_EXTENT = 1e-150


@dataclass(frozen=True)
class Domain:
    """An immutable planar domain: CCW outer ring and CW holes, float64 arrays of shape (n, 2)."""

    name: str
    outer: np.ndarray
    holes: tuple[np.ndarray, ...] = ()
    warnings: tuple[str, ...] = field(default=())
    #: Per ring, whether the loader reversed it to orient it; see :meth:`rings_as_given`.
    reversed_input: tuple[bool, ...] = field(default=())

    @property
    def rings(self) -> tuple[np.ndarray, ...]:
        return (self.outer, *self.holes)

    def rings_as_given(self) -> tuple[np.ndarray, ...]:
        """The rings in the input's own direction and starting point.

        Gmsh's frontal algorithms depend on where a curve loop starts and which way it runs;
        a baseline that should be what a user gets from Gmsh on their file uses this.
        """
        flags = self.reversed_input or (False,) * len(self.rings)
        return tuple(r[::-1].copy() if f else r for r, f in zip(self.rings, flags, strict=True))

    @property
    def n_boundary_edges(self) -> int:
        return sum(len(r) for r in self.rings)

    @property
    def area(self) -> float:
        return sum(planar.signed_area(r) for r in self.rings)

    @property
    def boundary_points(self) -> np.ndarray:
        """All boundary points, outer ring first then each hole, in ring order."""
        return np.concatenate(self.rings, axis=0)

    def segment_lengths(self) -> np.ndarray:
        return np.concatenate(
            [np.linalg.norm(np.roll(r, -1, axis=0) - r, axis=1) for r in self.rings]
        )


def parse_domain(
    data: Any,
    default_name: str = "domain",
    odd_boundary: OddBoundary = "split",
    duplicate_tolerance: float = DUPLICATE_TOLERANCE,
    min_points: int = 4,
) -> Domain:
    """Turn decoded JSON (either form) into a validated :class:`Domain`.

    ``min_points`` is the fewest points a ring may have: 4 when every point becomes a node (a
    quad mesh needs them), 3 for corners that a target size will discretise further.
    """
    if odd_boundary not in ("split", "error", "keep"):
        raise DomainError(f"odd_boundary must be 'split', 'error' or 'keep', not {odd_boundary!r}")
    warnings: list[str] = []
    _check_count(data)
    if isinstance(data, list):
        name = default_name
        points = _as_points(data, "boundary", min_points)
        points = _drop_duplicates(points, "boundary", warnings, duplicate_tolerance, min_points)
        outer, holes = _split_cut_lines(points, warnings)
    elif isinstance(data, dict):
        unknown = sorted(set(data) - {"name", "outer", "holes"})
        if unknown:
            raise DomainError(
                f"unknown key {unknown[0]!r} in domain object (expected 'name', 'outer', 'holes')"
            )
        if "outer" not in data:
            raise DomainError("domain object has no 'outer' ring")
        name = data.get("name", default_name)
        if not isinstance(name, str) or not name.strip():
            raise DomainError("domain 'name' must be a non-empty string")
        outer = _drop_duplicates(
            _as_points(data["outer"], "outer ring", min_points),
            "outer ring",
            warnings,
            duplicate_tolerance,
            min_points,
        )
        raw_holes = data.get("holes", [])
        if not isinstance(raw_holes, list):
            raise DomainError("'holes' must be a list of rings")
        holes = [
            _drop_duplicates(
                _as_points(h, f"hole {k}", min_points),
                f"hole {k}",
                warnings,
                duplicate_tolerance,
                min_points,
            )
            for k, h in enumerate(raw_holes)
        ]
    else:
        raise DomainError(
            "a domain must be a JSON list of [x, y] points or an object with an 'outer' ring, "
            f"not a JSON {type(data).__name__}"
        )
    outer, holes, reversed_ = _validate(outer, holes)
    domain = Domain(
        name=name,
        outer=outer,
        holes=tuple(holes),
        warnings=tuple(warnings),
        reversed_input=reversed_,
    )
    return fix_parity(domain, odd_boundary)


def _check_count(data: Any) -> None:
    """Refuse more than :data:`MAX_BOUNDARY_POINTS` points before looking at any of them."""
    if isinstance(data, list):
        rings = [data]
    elif isinstance(data, dict):
        holes = data.get("holes", [])
        rings = [data.get("outer", []), *(holes if isinstance(holes, list) else [])]
    else:
        return
    total = sum(len(r) for r in rings if isinstance(r, list))
    if total > MAX_BOUNDARY_POINTS:
        raise DomainError(
            f"the boundary has {total:,} points; more than {MAX_BOUNDARY_POINTS:,} is refused"
        )


def _as_points(raw: Any, what: str, min_points: int = 4) -> np.ndarray:
    if not isinstance(raw, list):
        raise DomainError(f"{what} must be a list of [x, y] points")
    for i, pt in enumerate(raw):
        # JSON's own types, the common case, without the generator below (5x faster).
        if type(pt) is list and len(pt) == 2:
            tx, ty = type(pt[0]), type(pt[1])
            if (tx is float or tx is int) and (ty is float or ty is int):
                continue
        if (
            not isinstance(pt, list | tuple)
            or len(pt) != 2
            or not all(isinstance(c, int | float) and not isinstance(c, bool) for c in pt)
        ):
            raise DomainError(f"{what} point {i} is not a pair of numbers: {_short(pt)}")
    arr = np.asarray(raw, dtype=np.float64).reshape(-1, 2)
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise DomainError(f"{what} point {i} has a non-finite coordinate: {_short(raw[i])}")
    big = (np.abs(arr) > MAX_COORDINATE).any(axis=1)
    if big.any():
        i = int(np.argmax(big))
        raise DomainError(
            f"{what} point {i} has a coordinate too large: {_short(raw[i])} exceeds "
            f"{MAX_COORDINATE:g} in magnitude"
        )
    if len(arr) < min_points:
        raise DomainError(f"{what} has {len(arr)} points; a quad mesh needs at least {min_points}")
    return arr


def _short(obj: Any) -> str:
    s = json.dumps(obj) if _jsonable(obj) else repr(obj)
    return s if len(s) <= 40 else s[:37] + "..."


def _jsonable(obj: Any) -> bool:
    try:
        json.dumps(obj, allow_nan=True)
    except (TypeError, ValueError):
        return False
    return True


def _drop_duplicates(
    points: np.ndarray, what: str, warnings: list[str], tolerance: float, min_points: int = 4
) -> np.ndarray:
    """Drop points that coincide with their predecessor (cyclically), keeping the first.

    A point is dropped when it lies within the tolerance of the last point kept. Where the
    previous point was kept that is a test against the previous point, done for all points at
    once; only a run that starts with a dropped point is walked, up to its next kept point.
    """
    n = len(points)
    extent = float(np.ptp(points, axis=0).max())
    if 0.0 < extent < MIN_EXTENT:  # all one point: the distinct-count message below says so
        raise DomainError(
            f"{what} spans only {extent:.3g}: rings less than {MIN_EXTENT:g} across are refused"
        )
    diag = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    tol = tolerance * diag
    keep = np.ones(n, dtype=bool)
    step = np.diff(points, axis=0)
    close = np.flatnonzero(np.sqrt(step[:, 0] ** 2 + step[:, 1] ** 2) <= tol) + 1
    at = 0  # positions below ``at`` are settled
    xs, ys = points[:, 0].tolist(), points[:, 1].tolist()
    for i in close.tolist():
        if i < at:
            continue
        last = i - 1  # kept: it follows a kept point at a distance above tol, or starts
        # A short run is walked in Python (numpy's call overhead would dominate), with the
        # same float operations as the vectorised test; a long one in windows.
        j, stop = i, min(i + 16, n)
        while j < stop:
            dx, dy = xs[j] - xs[last], ys[j] - ys[last]
            if math.sqrt(dx * dx + dy * dy) > tol:  # x * x, as numpy's x ** 2 (not pow)
                break
            j += 1
        if j == stop and j < n:
            j = _first_far(points, last, j, tol)
        keep[i:j] = False
        at = j + 1  # j is kept (or the end): after it the predecessor rule holds again
    # The loop closes on itself: trailing points that equal the first are the closing repeat.
    kept = np.flatnonzero(keep)
    gap = points[kept[1:]] - points[0]
    near = np.sqrt(gap[:, 0] ** 2 + gap[:, 1] ** 2) <= tol
    trailing = len(near) if near.all() else int(np.argmin(near[::-1]))
    keep[kept[len(kept) - trailing :]] = False
    dropped = np.flatnonzero(~keep)
    if len(dropped):
        listed = ", ".join(str(int(i)) for i in dropped[:5]) + (" ..." if len(dropped) > 5 else "")
        warnings.append(
            f"{what}: dropped {len(dropped)} point(s) that coincide with the previous one "
            f"(index {listed})"
        )
    out = points[keep]
    if len(out) < min_points:
        raise DomainError(
            f"{what} has {len(out)} distinct points; a quad mesh needs at least {min_points}"
        )
    return out


def _first_far(points: np.ndarray, last: int, i: int, tol: float) -> int:
    """The first index from ``i`` on whose point is farther than ``tol`` from ``points[last]``
    (``len(points)`` if none), looked for in windows that double."""
    n, width = len(points), 16
    while i < n:
        d = points[i : i + width] - points[last]
        far = np.flatnonzero(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2) > tol)
        if len(far):
            return i + int(far[0])
        i, width = i + width, width * 2
    return n


def _split_cut_lines(
    points: np.ndarray, warnings: list[str]
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Recognise a loop that walks a cut line to a hole and back, and split it apart.

    The pattern (paper domain D8): ``outer .. a, cut .., s, hole .., e, .. cut, b, .. outer`` where
    the cut is walked forward to the hole and backward from it (``p[a-k] == p[b+k]`` along the
    whole cut, indices cyclic) and the hole starts and ends at the same point ``p[s] == p[e]``.
    The cut's interior points are not boundary and are dropped; of the two loops the one with the
    larger area is the outer ring, so it does not matter where the list starts. Several holes are
    split off one after another.
    """
    holes: list[np.ndarray] = []
    ids = np.arange(len(points))  # original indices, for messages
    pts = points
    while True:
        pairs = _repeated_pairs(pts)
        if not pairs:
            return pts, holes
        n = len(pts)
        i, j = pairs[0]
        lo, hi = i, j  # walk outward along the cut (i backwards, j forwards)
        for _ in range(n):
            if (hi - lo) % n >= n - 2 or not _same(pts[(lo - 1) % n], pts[(hi + 1) % n]):
                break
            lo, hi = (lo - 1) % n, (hi + 1) % n
        s, e = i, j  # walk inward to the hole
        for _ in range(n):
            if (e - s) % n <= 2 or not _same(pts[(s + 1) % n], pts[(e - 1) % n]):
                break
            s, e = (s + 1) % n, (e - 1) % n
        inner = pts[np.arange(s, s + (e - s) % n) % n]
        outer_idx = np.arange(hi + 1, hi + 1 + (lo - hi) % n) % n
        outer = pts[outer_idx]
        if len(inner) < 3 or len(outer) < 3:
            raise DomainError(
                f"boundary touches itself at points {ids[i]} and {ids[j]} ({_fmt(pts[i])}) "
                "without enclosing a hole"
            )
        if abs(planar.signed_area(inner)) > abs(planar.signed_area(outer)):
            inner, outer = outer, inner
            outer_idx = np.arange(s, s + (e - s) % n) % n
        # Start the outer ring where the input started, for baselines that mesh it as given.
        first = int(np.argmin(ids[outer_idx]))
        outer, outer_idx = np.roll(outer, -first, axis=0), np.roll(outer_idx, -first)
        cut_points = (s - lo) % n - 1
        warnings.append(
            f"boundary walks a cut line twice (points {ids[lo]}-{ids[s]} and "
            f"{ids[e]}-{ids[hi]}): split into an outer ring and a hole of {len(inner)} points; "
            f"{max(cut_points, 0)} interior cut-line point(s) dropped"
        )
        holes.append(inner)
        pts = outer
        ids = ids[outer_idx]


def _same(p: np.ndarray, q: np.ndarray) -> bool:
    return bool(np.all(p == q))


def _repeated_pairs(pts: np.ndarray) -> list[tuple[int, int]]:
    """For every point that occurs more than once, its first and last index; sorted."""
    if len(pts) < 2:
        return []
    order = np.lexsort((np.arange(len(pts)), pts[:, 1], pts[:, 0]))
    s = pts[order]
    same = (s[1:] == s[:-1]).all(axis=1)
    if not same.any():
        return []
    # Runs of equal points in sorted order; indices ascend within a run.
    starts = np.flatnonzero(np.concatenate(([True], ~same)))
    ends = np.concatenate((starts[1:], [len(pts)])) - 1
    repeated = ends > starts
    pairs = zip(order[starts[repeated]].tolist(), order[ends[repeated]].tolist(), strict=True)
    return sorted(pairs)


def _fmt(p: np.ndarray) -> str:
    return f"{p[0]:.6g}, {p[1]:.6g}"


def _validate(
    outer: np.ndarray, holes: list[np.ndarray]
) -> tuple[np.ndarray, list[np.ndarray], tuple[bool, ...]]:
    """The rings oriented (outer CCW, holes CW) and, per ring, whether it was reversed.

    Refuses a ring that visits a point twice, intersects itself or encloses zero area (each
    ring in turn, in that order), then a hole that crosses or touches the outer ring, lies
    outside it, or crosses, touches or lies inside an earlier hole (each hole in turn): the
    first problem in that order is the message. Indices name points of the rings as given.

    One sweep over all rings settles the common case of a valid domain; the searches for the
    first problem run only when there is one (:mod:`freemesh.geom.ring_checks`).
    """
    rings = [("outer ring", outer)] + [(f"hole {k}", h) for k, h in enumerate(holes)]
    repeated = [_repeated_pairs(ring) for _, ring in rings]
    first: tuple[int, int] | None = None
    if not holes:  # one ring: its search is the sweep, and answers at once
        first = None if repeated[0] else ring_checks.self_crossing(outer)
        meeting = bool(repeated[0]) or first is not None
        crossing = iter((first is not None,))
    else:
        unrepeated = [ring for (_, ring), rep in zip(rings, repeated, strict=True) if not rep]
        meeting = bool(any(repeated)) or ring_checks.any_meeting(unrepeated)
        crossing = iter(ring_checks.self_crossing_rings(unrepeated) if meeting else ())
    areas = []
    for (what, ring), rep in zip(rings, repeated, strict=True):
        if rep:
            i, j = rep[0]
            raise DomainError(
                f"{what} visits the same point twice (points {i} and {j}: {_fmt(ring[i])})"
            )
        if meeting and next(crossing):
            i, j = first or ring_checks.self_crossing(ring)
            n = len(ring)
            raise DomainError(
                f"{what} intersects itself: segment {i}-{(i + 1) % n} meets segment "
                f"{j}-{(j + 1) % n} near ({_fmt(_meeting_point(ring, i, j))})"
            )
        area = planar.signed_area(ring)
        scale = float(np.ptp(ring, axis=0).max()) ** 2
        if abs(area) <= 1e-12 * scale or scale == 0.0:
            raise DomainError(f"{what} encloses zero area")
        areas.append(area)
    if holes:
        _check_holes(outer, holes, meeting)
    reversed_ = (areas[0] < 0, *(a > 0 for a in areas[1:]))
    outer = outer[::-1].copy() if reversed_[0] else outer
    holes = [h[::-1].copy() if r else h for h, r in zip(holes, reversed_[1:], strict=True)]
    return outer, holes, tuple(bool(r) for r in reversed_)


def _check_holes(outer: np.ndarray, holes: list[np.ndarray], meeting: bool) -> None:
    """The hole checks of :func:`_validate`, on simple rings; ``meeting``: whether any two
    edges of the domain meet (if not, no hole crosses or touches anything)."""
    met = ring_checks.first_ring_meeting(outer, holes) if meeting else None
    limit = len(holes) - 1 if met is None else met
    firsts = np.array([h[0] for h in holes[: limit + 1]])
    away = ring_checks.first_point_outside(firsts, outer)
    nested = ring_checks.nested_pairs(holes, limit)
    found = [x for x in (met, away, None if nested is None else nested[1]) if x is not None]
    if not found:
        return
    k = min(found)
    hole = holes[k]
    if k == met:
        hit = ring_checks.first_edge_meeting(hole, outer)
        if hit is not None:
            raise DomainError(
                f"hole {k} crosses or touches the outer ring near ({_fmt(hole[hit[0]])})"
            )
    if k == away:
        i = ring_checks.first_point_outside(hole, outer)
        raise DomainError(f"hole {k} lies outside the outer ring (point {i}: {_fmt(hole[i])})")
    crossed = ring_checks.first_ring_meeting(hole, holes[:k]) if k == met else None
    inside = nested[0] if nested is not None and nested[1] == k else None
    if crossed is not None and (inside is None or crossed <= inside):
        raise DomainError(f"holes {crossed} and {k} cross or touch")
    raise DomainError(f"holes {inside} and {k} overlap (one lies inside the other)")


def _meeting_point(ring: np.ndarray, i: int, j: int) -> np.ndarray:
    n = len(ring)
    a, b = ring[i], ring[(i + 1) % n]
    c, d = ring[j], ring[(j + 1) % n]
    denom = planar.cross2(b - a, d - c)
    if abs(denom) < 1e-300:
        return c
    t = planar.cross2(c - a, d - c) / denom
    return a + float(np.clip(t, 0.0, 1.0)) * (b - a)


# ---------------------------------------------------------------------------------------------
# Parity


def fix_parity(domain: Domain, odd_boundary: OddBoundary = "split") -> Domain:
    """Make the total number of boundary edges even by splitting the longest segment.

    ``keep`` leaves an odd boundary as it is: for quad-dominant baselines, which may leave a
    triangle, and which should see the boundary exactly as given.
    """
    total = domain.n_boundary_edges
    if total % 2 == 0 or odd_boundary == "keep":
        return domain
    if odd_boundary == "error":
        raise DomainError(
            f"the boundary has {total} edges, an odd number, so no all-quad mesh can keep it "
            "(use --odd-boundary split to add a midpoint to the longest segment)"
        )
    rings = list(domain.rings)
    lengths = [np.linalg.norm(np.roll(r, -1, axis=0) - r, axis=1) for r in rings]
    k = int(np.argmax([seg.max() for seg in lengths]))
    i = int(np.argmax(lengths[k]))
    ring = rings[k]
    mid = 0.5 * (ring[i] + ring[(i + 1) % len(ring)])
    rings[k] = np.insert(ring, i + 1, mid, axis=0)
    what = "outer ring" if k == 0 else f"hole {k - 1}"
    warning = (
        f"the boundary has {total} edges (odd): split the longest segment ({what} points "
        f"{i}-{(i + 1) % len(ring)}, length {lengths[k][i]:.6g}) at its midpoint ({_fmt(mid)})"
    )
    return replace(
        domain,
        outer=rings[0],
        holes=tuple(rings[1:]),
        warnings=(*domain.warnings, warning),
    )
