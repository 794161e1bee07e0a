"""Domains: cleaning, validating and orienting the boundary to be meshed.

A :class:`Domain` is an outer ring, counter-clockwise, and zero or more holes, clockwise, all in
y-up axes (see :mod:`freemesh.geom.planar`). Every point given in the input is kept exactly; the
only points the loader may add are the midpoint of the longest segment when the total number of
boundary edges is odd (a quad mesh needs an even count), and it drops only consecutive duplicate
points and the interior points of a cut line that joins a hole to the outer ring.

:func:`parse_domain` takes the two JSON forms of CONTRACTS.md, decoded: the paper authors'
point list ``[[x, y], ...]`` and the native object ``{"name": ..., "outer": [...], "holes":
[[...], ...]}``; files are read by :mod:`freemesh.io.domain_files`.
"""

from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from freemesh.errors import DomainError
from freemesh.geom import planar

OddBoundary = Literal["split", "error", "keep"]

#: Consecutive points closer than this fraction of the bounding-box diagonal are duplicates.
DUPLICATE_TOLERANCE = 1e-5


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
    reversed_ = (planar.signed_area(outer) < 0, *(planar.signed_area(h) > 0 for h in holes))
    outer, holes = _validate(outer, holes)
    domain = Domain(
        name=name,
        outer=outer,
        holes=tuple(holes),
        warnings=tuple(warnings),
        reversed_input=tuple(bool(r) for r in reversed_),
    )
    return fix_parity(domain, odd_boundary)


def _as_points(raw: Any, what: str, min_points: int = 4) -> np.ndarray:
    if not isinstance(raw, list):
        raise DomainError(f"{what} must be a list of [x, y] points")
    for i, pt in enumerate(raw):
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
    """Drop points that coincide with their predecessor (cyclically), keeping the first."""
    diag = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    tol = tolerance * diag
    keep = np.ones(len(points), dtype=bool)
    last = 0
    for i in range(1, len(points)):
        if np.linalg.norm(points[i] - points[last]) <= tol:
            keep[i] = False
        else:
            last = i
    # The loop closes on itself: a last point equal to the first is the closing repeat.
    while keep.sum() > 1:
        j = int(np.flatnonzero(keep)[-1])
        if np.linalg.norm(points[j] - points[0]) <= tol:
            keep[j] = False
        else:
            break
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
    seen: dict[tuple[float, float], list[int]] = defaultdict(list)
    for k, (x, y) in enumerate(pts.tolist()):
        seen[(x, y)].append(k)
    pairs = [(v[0], v[-1]) for v in seen.values() if len(v) > 1]
    return sorted(pairs)


def _fmt(p: np.ndarray) -> str:
    return f"{p[0]:.6g}, {p[1]:.6g}"


def _validate(outer: np.ndarray, holes: list[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
    rings = [("outer ring", outer)] + [(f"hole {k}", h) for k, h in enumerate(holes)]
    for what, ring in rings:
        if len(_repeated_pairs(ring)):
            i, j = _repeated_pairs(ring)[0]
            raise DomainError(
                f"{what} visits the same point twice (points {i} and {j}: {_fmt(ring[i])})"
            )
        crossings = planar.ring_self_crossings(ring)
        if crossings:
            i, j = crossings[0]
            n = len(ring)
            raise DomainError(
                f"{what} intersects itself: segment {i}-{(i + 1) % n} meets segment "
                f"{j}-{(j + 1) % n} near ({_fmt(_meeting_point(ring, i, j))})"
            )
        area = planar.signed_area(ring)
        scale = float(np.ptp(ring, axis=0).max()) ** 2
        if abs(area) <= 1e-12 * scale or scale == 0.0:
            raise DomainError(f"{what} encloses zero area")
    outer = outer if planar.signed_area(outer) > 0 else outer[::-1].copy()
    holes = [h if planar.signed_area(h) < 0 else h[::-1].copy() for h in holes]
    for k, hole in enumerate(holes):
        hits = planar.ring_crossings(hole, outer)
        if hits:
            i, _ = hits[0]
            raise DomainError(f"hole {k} crosses or touches the outer ring near ({_fmt(hole[i])})")
        outside = ~planar.points_in_ring(hole, outer)
        if outside.any():
            i = int(np.argmax(outside))
            raise DomainError(f"hole {k} lies outside the outer ring (point {i}: {_fmt(hole[i])})")
        for m in range(k):
            other = holes[m]
            if planar.ring_crossings(hole, other):
                raise DomainError(f"holes {m} and {k} cross or touch")
            if (
                planar.points_in_ring(hole[:1], other)[0]
                or planar.points_in_ring(other[:1], hole)[0]
            ):
                raise DomainError(f"holes {m} and {k} overlap (one lies inside the other)")
    return outer, holes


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
