"""Several regions meshed as one conforming mesh: boundaries snapped and noded against each
other, every shared curve discretised once, and each region's boundary made even.

A region is a name and one or more polygons (a material that may come in pieces); a polygon is
its rings (``(n, 2)`` arrays, the outer first, either orientation). Regions may touch along
edges but not overlap. The result is a :class:`RegionSet`: one :class:`~freemesh.geom.domain.Domain`
per polygon ("part"), in which a point shared with a neighbour is bitwise the same float pair in
both, so the parts' meshes join by their coordinates.

Steps (:func:`conforming_regions`):

1. snapping, within ``snap`` of the bounding-box diagonal of all the regions (default
   :data:`~freemesh.geom.discretise.SNAP`, ``--snap``): vertices closer than that become one
   point, and a vertex of one ring that close to another ring's edge is inserted there (a
   T-junction), so that touching edges are made of the same segments, however their
   coordinates were rounded; a warning says how far that moved any point;
2. what still overlaps, or is left between two regions as a hole of their union, is a sliver
   when thinner than the tolerance (twice its area over its perimeter): it goes to one side
   (the first region in order), with a warning; anything thicker is a real overlap, refused
   with its area and where it is;
3. with a :class:`~freemesh.geom.discretise.Sizing` the network of the regions' outlines is
   resampled along its own path (:func:`freemesh.geom.resample.resample_network`: junctions and
   corners kept, each shared chain resampled once, every part made even); with a plain size
   (or ``keep_points``) each segment between two consecutive points is a curve that gets
   ``round(L / size)`` sub-segments (at least one; one without a size, the points kept as
   given), and every part needs an even number of boundary edges (:func:`parity_increments`):
   one more sub-segment on a curve flips the parity of the one or two parts that use it, so the
   curves that get one are the edges of a spanning tree of the parts (and the outside),
   cheapest first, settled from the leaves in.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, replace

import numpy as np

from freemesh.errors import DomainError
from freemesh.geom.discretise import SNAP, Sizing, extra_segment_cost, spacing_warning
from freemesh.geom.domain import MAX_BOUNDARY_POINTS, Domain, OddBoundary, parse_domain

#: Rounds of sliver resolution (each gives slivers away and snaps the result again).
SLIVER_ROUNDS = 3


@dataclass(frozen=True)
class RegionSet:
    """Parts (one domain per polygon) of named regions that share boundary points exactly."""

    name: str
    names: tuple[str, ...]
    parts: tuple[Domain, ...]
    #: Index into ``names`` of every part.
    part_region: tuple[int, ...]
    warnings: tuple[str, ...] = ()

    @property
    def area(self) -> float:
        return sum(p.area for p in self.parts)

    @property
    def n_boundary_edges(self) -> int:
        return sum(p.n_boundary_edges for p in self.parts)


def halved(geometry: Domain | RegionSet) -> Domain | RegionSet:
    """Every boundary segment split at its midpoint ``0.5 * (a + b)``: the same float pair from
    either end, so parts that shared a segment share its midpoint. Every part stays even."""
    if isinstance(geometry, RegionSet):
        return replace(geometry, parts=tuple(halved(p) for p in geometry.parts))
    rings = []
    for ring in geometry.rings:
        mids = 0.5 * (ring + np.roll(ring, -1, axis=0))
        rings.append(np.stack([ring, mids], axis=1).reshape(-1, 2))
    return replace(geometry, outer=rings[0], holes=tuple(rings[1:]), reversed_input=())


def parity_increments(
    counts: np.ndarray, owners: list[tuple[int, ...]], cost: np.ndarray, n_parts: int
) -> np.ndarray:
    """``counts`` (segments per curve) with one more on the fewest, cheapest curves that make
    every part's total even.

    ``owners[c]`` are the parts curve ``c`` bounds (one, or two on an interface); a curve of one
    part joins it to the outside, whose parity is free. A minimum spanning tree over the parts
    and the outside (edge weight: the cheapest curve between the two, ``cost``) is settled from
    the leaves: an odd part takes one more segment on the curve to its parent.
    """
    counts = np.array(counts, dtype=np.int64)
    parity = np.zeros(n_parts + 1, dtype=np.int64)
    best: dict[tuple[int, int], int] = {}
    for c, own in enumerate(owners):
        for p in own:
            parity[p] += counts[c]
        a, b = (own[0], n_parts) if len(own) == 1 else sorted(own[:2])
        key = (min(a, b), max(a, b))
        if key not in best or cost[c] < cost[best[key]]:
            best[key] = c
    parity %= 2
    if not parity[:n_parts].any():
        return counts
    adjacent: dict[int, list[tuple[float, int, int]]] = {k: [] for k in range(n_parts + 1)}
    for (a, b), c in best.items():
        adjacent[a].append((float(cost[c]), b, c))
        adjacent[b].append((float(cost[c]), a, c))
    # Prim's algorithm from the outside; heap entries (weight, part, parent, curve).
    heap = [(w, v, n_parts, c) for w, v, c in adjacent[n_parts]]
    heapq.heapify(heap)
    seen, order, parent = {n_parts}, [], {}
    while heap:
        _, v, up, c = heapq.heappop(heap)
        if v in seen:
            continue
        seen.add(v)
        order.append(v)
        parent[v] = (up, c)
        for w, u, c2 in adjacent[v]:
            if u not in seen:
                heapq.heappush(heap, (w, u, v, c2))
    for v in reversed(order):  # leaves first: a part settles its parity with its parent
        if parity[v]:
            up, c = parent[v]
            counts[c] += 1
            parity[v] ^= 1
            parity[up] ^= 1
    return counts


def conforming_regions(
    name: str,
    regions: list[tuple[str, list[list[np.ndarray]]]],
    size: float | Sizing | None = None,
    odd_boundary: OddBoundary = "split",
    *,
    snap: float = SNAP,
) -> RegionSet:
    """The parts of ``regions`` (``(name, polygons)`` pairs) snapped and noded against each
    other and discretised at ``size`` (module docstring). Without a size each segment stays
    one edge, and an odd part gets the midpoint of a segment (``odd_boundary="split"``, the
    longest that settles it, with a warning) or is refused (``"error"``); a boundary of very
    uneven spacing gets a warning that suggests a size.
    """
    names = [n for n, _ in regions]
    polygons = [
        (k, [np.asarray(r, dtype=np.float64) for r in poly])
        for k, (_, polys) in enumerate(regions)
        for poly in polys
    ]
    if not polygons:
        raise DomainError(f"'{name}' holds no polygon")
    total = sum(len(r) for _, rings in polygons for r in rings)
    if total > MAX_BOUNDARY_POINTS:
        raise DomainError(
            f"'{name}' has {total:,} boundary points in all; more than "
            f"{MAX_BOUNDARY_POINTS:,} is refused"
        )
    # Each polygon validated alone first (orientation, self-intersection, holes), unsplit. Only
    # exact repeats are dropped here: points closer than the snapping tolerance are merged
    # below across all rings alike, so that two neighbours drop the same ones.
    parts = [
        _part(names[k], rings, odd_boundary="keep", min_points=3, duplicate_tolerance=0.0)
        for k, rings in polygons
    ]
    region_of = [k for k, _ in polygons]
    labels = [names[k] for k in region_of]
    every = np.concatenate([np.concatenate(p.rings) for p in parts])
    extent = float(np.hypot(*np.ptp(every, axis=0)))
    tol = snap * extent
    warnings: list[str] = []
    points, rings = _snapped(parts, labels, tol, extent, snap, warnings)
    if isinstance(size, Sizing) and not size.keep_points:
        from freemesh.geom.resample import resample_network

        resampled = resample_network(points, rings, size, f"the regions of '{name}'")
        out = [
            _part(part.name, new_rings, odd_boundary="error", duplicate_tolerance=0.0)
            for part, new_rings in zip(parts, resampled, strict=True)
        ]
        return RegionSet(
            name=name,
            names=tuple(names),
            parts=tuple(out),
            part_region=tuple(region_of),
            warnings=tuple(w for p in parts for w in p.warnings) + tuple(warnings),
        )
    if isinstance(size, Sizing):
        size = size.straight
    curves, owners, uses = _curves(rings, labels)
    a, b = points[curves[:, 0]], points[curves[:, 1]]
    lengths = np.linalg.norm(b - a, axis=1)
    if size is None:
        counts = np.ones(len(curves), dtype=np.int64)
        cost = -lengths  # split the longest
        w = spacing_warning(f"the regions of '{name}'", _network_area(points, rings), lengths)
        warnings.extend([w] if w else [])
    else:
        counts = np.maximum(1, np.rint(lengths / size).astype(np.int64))
        cost = extra_segment_cost(lengths, counts, size)
    fixed = parity_increments(counts, owners, cost, len(parts))
    split = np.flatnonzero(fixed != counts)
    if size is None and len(split):  # points as nodes: only a midpoint makes a part even
        odd = sorted({names[region_of[p]] for c in split for p in owners[c]})
        if odd_boundary == "error":
            raise DomainError(
                f"region(s) {', '.join(odd)} have an odd number of boundary edges, so no "
                "all-quad mesh can keep them (use --odd-boundary split)"
            )
        if odd_boundary == "keep":
            fixed = counts
        else:
            warnings.append(
                f"split {len(split)} segment(s) at the midpoint to make the boundaries of "
                f"{', '.join(odd)} even"
            )
    counts = fixed
    sub = [a[c] + (np.arange(n)[:, None] / n) * (b[c] - a[c]) for c, n in enumerate(counts)]
    out = []
    for p, part in enumerate(parts):
        new_rings = []
        for ring_uses in uses[p]:
            pts = [
                sub[c] if forward else np.concatenate([b[c][None], sub[c][1:][::-1]])
                for c, forward in ring_uses
            ]
            new_rings.append(np.concatenate(pts).tolist())
        keep = "keep" if odd_boundary == "keep" else "error"
        out.append(_part(part.name, new_rings, odd_boundary=keep, duplicate_tolerance=0.0))
    return RegionSet(
        name=name,
        names=tuple(names),
        parts=tuple(out),
        part_region=tuple(region_of),
        warnings=tuple(w for p in parts for w in p.warnings) + tuple(warnings),
    )


def _network_area(points: np.ndarray, rings: list[list[np.ndarray]]) -> float:
    from freemesh.geom.planar import signed_area

    return sum(
        max(0.0, abs(signed_area(points[r[0]])) - sum(abs(signed_area(points[h])) for h in r[1:]))
        for r in rings
    )


def _snapped(
    parts: list[Domain],
    labels: list[str],
    tol: float,
    extent: float,
    snap: float,
    warnings: list[str],
) -> tuple[np.ndarray, list[list[np.ndarray]]]:
    """The parts noded within ``tol`` (:func:`_noded`) and their slivers given away
    (:func:`_slivers`), snapped again after each change; one warning for what snapping moved
    and one for the slivers."""
    moved, dropped, given = 0.0, 0, []
    rings_xy = [list(p.rings) for p in parts]
    for _ in range(SLIVER_ROUNDS + 1):
        points, rings, m, d = _noded_rings(rings_xy, tol)
        moved, dropped = max(moved, m), dropped + d
        shapes = _shapes(points, rings, labels)
        changed = _slivers(shapes, labels, tol, given)
        if changed is None:
            break
        rings_xy = changed
    else:
        raise DomainError(
            f"regions {', '.join(sorted(set(labels)))}: slivers between them remain after "
            f"{SLIVER_ROUNDS} rounds of snapping (try a larger --snap)"
        )
    shown = f"{tol:.3g} (--snap {snap:g} of the extent {extent:.4g})"
    # Rounding of a point exactly on an edge moves it by about 1e-16 of the extent: no news.
    if moved > 1e-12 * extent or dropped:
        warnings.append(
            f"snapped the regions' points and edges closer than {shown} together (moving points "
            f"by up to {moved:.3g}" + (f"; {dropped} point(s) merged away)" if dropped else ")")
        )
    if given:
        pairs = sorted({(a, b) for a, b, _ in given})
        area = sum(x for _, _, x in given)
        what = ", ".join(f"'{b}' to '{a}'" if a != b else f"'{a}'" for a, b in pairs[:4])
        warnings.append(
            f"gave {len(given)} sliver(s) thinner than {tol:.3g} (area {area:.3g} in all) to one "
            f"side: {what}" + (" ..." if len(pairs) > 4 else "")
        )
    return points, rings


def _noded_rings(
    rings_xy: list[list[np.ndarray]], tol: float
) -> tuple[np.ndarray, list[list[np.ndarray]], float, int]:
    """:func:`_noded` on rings as coordinates, and how far it moved any point and how many
    consecutive points of a ring it merged into one (dropped)."""
    points, rings, moved = _noded_points(rings_xy, tol)
    dropped = 0
    out = []
    for part in rings:
        new = []
        for r in part:
            keep = r != np.roll(r, 1)  # snapping made neighbours one point
            dropped += int((~keep).sum())
            new.append(r[keep] if keep.any() else r[:1])
        out.append(new)
    return points, out, moved, dropped


def _shapes(points: np.ndarray, rings: list[list[np.ndarray]], labels: list[str]) -> list:
    """The parts as shapely polygons, each ring checked to still have three points."""
    from shapely.geometry import Polygon

    shapes = []
    for k, part in enumerate(rings):
        if any(len(r) < 3 for r in part):
            raise DomainError(
                f"region '{labels[k]}': a ring collapses to fewer than three points when "
                "points closer than the snapping tolerance are merged (try a smaller --snap)"
            )
        shapes.append(Polygon(points[part[0]], [points[h] for h in part[1:]]))
    return shapes


def _slivers(
    shapes: list, labels: list[str], tol: float, given: list[tuple[str, str, float]]
) -> list[list[np.ndarray]] | None:
    """Overlaps and gaps between parts after snapping: a piece thinner than ``tol`` (twice its
    area over its perimeter) goes to the earlier part, noted in ``given``; the parts' new
    rings, or None when nothing changed. A thicker overlap is refused with its area and where;
    a thicker gap is a hole the regions leave, which is no error."""
    import shapely

    tree = shapely.STRtree(shapes)
    changed = set()
    shapes = list(shapes)
    i_all, j_all = tree.query(shapes, predicate="intersects")
    for i, j in zip(i_all.tolist(), j_all.tolist(), strict=True):
        if i >= j:
            continue
        common = shapes[i].intersection(shapes[j])
        area = common.area
        # Overlaps of no area but rounding's: the same points in both, nothing to do.
        if area <= 1e-12 * min(shapes[i].area, shapes[j].area):
            continue
        pieces = [g for g in getattr(common, "geoms", [common]) if g.area > 0]
        thick = [g for g in pieces if 2.0 * g.area / max(g.length, 1e-300) > tol]
        if thick:
            big = max(thick, key=lambda g: g.area)
            x, y = big.representative_point().coords[0]
            what = (
                f"'{labels[i]}' and '{labels[j]}'"
                if labels[i] != labels[j]
                else f"two polygons of '{labels[i]}'"
            )
            raise DomainError(
                f"regions {what} overlap (area {area:.6g} in common, near ({x:.6g}, {y:.6g}))"
            )
        shapes[j] = _largest(shapes[j].difference(shapes[i]))
        changed.add(j)
        given.append((labels[i], labels[j], area))
    for gap in _gaps(shapes):
        if 2.0 * gap.area / max(gap.length, 1e-300) > tol:
            continue
        near = [k for k in tree.query(gap, predicate="intersects").tolist()]
        if not near:
            continue
        # The neighbour that shares the most of the gap's outline takes it.
        k = max(near, key=lambda k: shapes[k].boundary.intersection(gap.boundary).length)
        shapes[k] = _largest(shapes[k].union(gap))
        changed.add(k)
        given.append((labels[k], labels[k], gap.area))
    if not changed:
        return None
    return [
        [np.asarray(r.coords, dtype=np.float64)[:-1, :2] for r in (g.exterior, *g.interiors)]
        for g in shapes
    ]


def _gaps(shapes: list) -> list:
    """The bounded faces of the parts' noded outlines that no part covers: the holes the
    parts leave between them, also where they touch at single points only (a union would be
    a MultiPolygon there, with no hole)."""
    import shapely

    lines = shapely.union_all([s.boundary for s in shapes])
    faces = list(shapely.get_parts(shapely.polygonize(list(shapely.get_parts(lines)))))
    if not faces:
        return []
    tree = shapely.STRtree(shapes)
    inside = [f.representative_point() for f in faces]
    covered = set(tree.query(inside, predicate="within")[0].tolist())
    return [f for k, f in enumerate(faces) if k not in covered and f.area > 0]


def _largest(g):
    """A polygon: ``g`` when it is one, its largest polygon when an overlay made several."""
    polys = [p for p in getattr(g, "geoms", [g]) if p.geom_type == "Polygon" and p.area > 0]
    if not polys:
        raise DomainError("a region vanishes when a sliver is given to its neighbour")
    return max(polys, key=lambda p: p.area)


def _part(name: str, rings: list, **options) -> Domain:
    """A polygon as a domain, its errors naming the region."""
    try:
        return parse_domain(
            {
                "name": name,
                "outer": np.asarray(rings[0]).tolist(),
                "holes": [np.asarray(r).tolist() for r in rings[1:]],
            },
            **options,
        )
    except DomainError as exc:
        raise DomainError(f"region '{name}': {exc}") from None


def _noded(parts: list[Domain], tol: float) -> tuple[np.ndarray, list[list[np.ndarray]]]:
    """Shared point coordinates and every part's rings as point indices, with close vertices
    made one and vertices on another ring's edge inserted into it."""
    points, rings, _ = _noded_points([list(p.rings) for p in parts], tol)
    return points, rings


def _noded_points(
    parts: list[list[np.ndarray]], tol: float
) -> tuple[np.ndarray, list[list[np.ndarray]], float]:
    """:func:`_noded` of rings given as coordinates, and the farthest any point or edge moved
    (a point to the one it was merged with, an edge to a point inserted into it)."""
    flat = np.concatenate([np.concatenate(p) for p in parts])
    index = _snap(flat, tol)
    uniq, first = np.unique(index, return_index=True)
    remap = np.full(int(index.max()) + 1, -1, dtype=np.int64)
    remap[uniq] = np.arange(len(uniq))
    points = flat[first]
    ids = remap[index]
    moved = [float(np.max(np.linalg.norm(flat - points[ids], axis=1), initial=0.0))]
    rings, at = [], 0
    for p in parts:
        part_rings = []
        for r in p:
            part_rings.append(ids[at : at + len(r)])
            at += len(r)
        rings.append(part_rings)
    if len(parts) > 1:
        rings = [[_insert_on_edges(r, points, tol, moved) for r in pr] for pr in rings]
    return points, rings, max(moved)


def _snap(points: np.ndarray, tol: float) -> np.ndarray:
    """For every point, the index of the first point within ``tol`` of it (a grid of cells of
    side ``tol``, neighbouring cells searched)."""
    if tol <= 0.0:
        return np.unique(points, axis=0, return_inverse=True)[1].reshape(-1)
    cells = np.floor(points / tol).astype(np.int64)
    grid: dict[tuple[int, int], list[int]] = {}
    out = np.arange(len(points))
    for i, (cx, cy) in enumerate(cells.tolist()):
        hit = -1
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for j in grid.get((cx + dx, cy + dy), ()):
                    if np.hypot(*(points[i] - points[j])) <= tol:
                        hit = j if hit < 0 else min(hit, j)
        if hit >= 0:
            out[i] = out[hit]
        else:
            grid.setdefault((cx, cy), []).append(i)
    return out


def _insert_on_edges(
    ring: np.ndarray, points: np.ndarray, tol: float, moved: list[float] | None = None
) -> np.ndarray:
    """``ring`` (point indices) with every point lying strictly inside one of its edges
    inserted there, in order along the edge (the largest distance of an inserted point from
    its edge appended to ``moved``).

    "On the edge": within ``tol`` of its line and farther than ``tol`` from both its ends.
    The pairs to test come from an STRtree of the points queried with the edges (a distance
    a little over ``tol``, so that none is missed for rounding), so the cost is n log n for
    rings that share long borders; each pair is then decided by the formula above.
    """
    import shapely

    a = points[ring]
    b = points[np.roll(ring, -1)]
    lo = np.minimum(a, b).min(axis=0) - tol
    hi = np.maximum(a, b).max(axis=0) + tol
    near = np.flatnonzero(((points >= lo) & (points <= hi)).all(axis=1))
    near = np.setdiff1d(near, ring)
    if not len(near):
        return ring
    extent = float(np.max(hi - lo))
    tree = shapely.STRtree(shapely.points(points[near]))
    edges = shapely.linestrings(np.stack((a, b), axis=1))
    e, q = tree.query(edges, predicate="dwithin", distance=2.0 * tol + 1e-12 * extent)
    d = b[e] - a[e]
    length2 = np.maximum((d * d).sum(axis=1), 1e-300)
    rel = points[near][q] - a[e]
    t = (rel * d).sum(axis=1) / length2
    gap = np.abs(rel[:, 0] * d[:, 1] - rel[:, 1] * d[:, 0]) / np.sqrt(length2)
    length = np.sqrt(length2)
    on = (gap <= tol) & (t * length > tol) & ((1.0 - t) * length > tol)
    if moved is not None and on.any():
        moved.append(float(gap[on].max()))
    e, q, t = e[on], near[q[on]], t[on]
    # Each edge's start, then what lies on it by position along it (ties by point index).
    edge = np.concatenate((np.arange(len(ring)), e))
    inserted = np.concatenate((np.zeros(len(ring)), np.ones(len(e))))
    along = np.concatenate((np.zeros(len(ring)), t))
    ids = np.concatenate((ring, q)).astype(np.int64)
    order = np.lexsort((ids, along, inserted, edge))
    return ids[order]


def _curves(
    rings: list[list[np.ndarray]], labels: list[str]
) -> tuple[np.ndarray, list[tuple[int, ...]], list[list[list[tuple[int, bool]]]]]:
    """The distinct segments (point index pairs, smaller first), the parts each bounds, and
    every part's rings as ``(segment, forward)`` lists."""
    key_of: dict[tuple[int, int], int] = {}
    owners: list[list[int]] = []
    directions: list[list[bool]] = []
    uses = []
    for p, part_rings in enumerate(rings):
        part_uses = []
        for r in part_rings:
            ring_uses = []
            for i, j in zip(r.tolist(), np.roll(r, -1).tolist(), strict=True):
                key = (min(i, j), max(i, j))
                c = key_of.setdefault(key, len(key_of))
                if c == len(owners):
                    owners.append([])
                    directions.append([])
                owners[c].append(p)
                directions[c].append(i < j)
                ring_uses.append((c, i < j))
            part_uses.append(ring_uses)
        uses.append(part_uses)
    for c, own in enumerate(owners):
        if len(own) > 2 or (
            len(own) == 2 and (own[0] == own[1] or directions[c][0] == directions[c][1])
        ):
            who = " and ".join(sorted({f"'{labels[p]}'" for p in own}))
            raise DomainError(f"regions {who} overlap along a boundary segment")
    curves = np.array(sorted(key_of, key=key_of.get), dtype=np.int64).reshape(-1, 2)
    return curves, [tuple(o) for o in owners], uses
