"""Validity checks of boundary rings in O(n log^2 n), for outlines of up to millions of points.

Conventions are those of :mod:`freemesh.geom.planar`: points are ``float64`` arrays of shape
``(..., 2)`` in y-up axes; a ring is an ``(n, 2)`` array of distinct consecutive vertices whose
closing edge (last vertex back to the first) is implicit; edge ``i`` of a ring runs from vertex
``i`` to vertex ``(i + 1) % n``. Nothing here depends on a ring's orientation: outer rings and
holes may run either way. Every function is pure.

What "meet" means is what :func:`planar.ring_self_crossings` and :func:`planar.ring_crossings`
mean, and these functions give the same answers on the same input (a property test compares
them): two edges meet when they cross, touch or overlap (:func:`planar.segments_cross` with no
tolerance, which decides every pair here); two consecutive edges of a ring share their common
vertex and meet only when they fold back onto each other (collinear within a relative 1e-14,
opposite directions). The pairwise functions cost O(n^2); these find the pairs to test with a
plane sweep instead, so the hardest outlines (a star of 10^5 random spikes, whose edges'
bounding boxes all overlap, on which GEOS's own simplicity test takes 15 s) stay fast.

The sweep (:func:`_meeting_pairs`): the distinct x-coordinates of the vertices cut the plane into
vertical slabs, and a segment tree over the slabs stores every non-vertical edge at the
O(log n) nodes whose slab range it spans ("strands" of the node). If strands of one node meet
anywhere in its closed slab, two that are neighbours in their vertical order just inside its
left side meet (the argument of Shamos and Hoey: a strand between two that meet must meet one
of them first, and no point is a vertex of more than two edges), so only neighbours are
tested. An edge that reaches into a node's slab without spanning it (vertical edges included)
is clipped to the slab: if no strand meets it, both ends of the clipped piece lie between the
same two neighbouring strands, so it is tested against the strands next to its ends, found by
binary search. Every meeting point lies in some node's slab where one of the two edges is a
strand and the other a strand or a piece, except a vertex shared by two rings (found apart),
so an outline with a meeting always yields a pair to test. The order of the strands is
computed in floating point and only chooses the pairs; whether a pair meets is always
:func:`planar.segments_cross`'s verdict on the original points. Rounding in that order matters
only for a point within rounding error of a strand, where the pairwise test's own verdict is a
matter of rounding too.

Preconditions of the sweep, which the callers check first: no vertex repeats within a ring, and
no two consecutive edges fold back (a fold-back pair is excused as "adjacent", which would hide
what it covers). Coordinates are bounded (see :data:`freemesh.geom.domain.MAX_COORDINATE`), so
no product overflows.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from freemesh.geom import planar

#: Keys in the first prefix that :func:`_first_key` sweeps.
_FIRST_PROBE = 4096

#: Candidate pairs tested at once: bounds the working memory of the exact test.
_BLOCK = 1 << 20


# ---------------------------------------------------------------------------------------------
# Rings as segment sets


def _segments(rings: list[np.ndarray]) -> dict[str, np.ndarray]:
    """The edges of ``rings`` as flat arrays: endpoints ``a``, ``b``, the ring of each edge, its
    index in the ring and the ring's size (for adjacency)."""
    sizes = np.array([len(r) for r in rings], dtype=np.int64)
    a = np.concatenate(rings) if rings else np.zeros((0, 2))
    ring = np.repeat(np.arange(len(rings)), sizes)
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.int64)
    index = np.arange(len(a)) - starts[ring]
    size = sizes[ring]
    following = starts[ring] + (index + 1) % np.maximum(size, 1)
    return {"a": a, "b": a[following], "ring": ring, "index": index, "size": size}


def _subset(segs: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, np.ndarray]:
    return {k: v[mask] for k, v in segs.items()}


# ---------------------------------------------------------------------------------------------
# Public checks


def fold_backs(ring: np.ndarray) -> np.ndarray:
    """Indices ``i`` where edge ``i`` and edge ``i + 1`` (cyclically) fold back onto each other:
    the rule of :func:`planar.ring_self_crossings` for consecutive edges, vectorised."""
    return np.flatnonzero(_folds(_segments([ring])))


def _folds(segs: dict[str, np.ndarray]) -> np.ndarray:
    """Per edge, whether it and the next edge of its ring fold back (:func:`fold_backs`)."""
    u = segs["b"] - segs["a"]
    following = np.arange(len(u)) - segs["index"] + (segs["index"] + 1) % segs["size"]
    v = u[following]
    cross = planar.cross2(u, v)
    scale = np.sum(u * u, axis=1) + np.sum(v * v, axis=1)
    return (np.abs(cross) <= 1e-14 * scale) & (np.sum(u * v, axis=1) < 0)


def self_crossing(ring: np.ndarray) -> tuple[int, int] | None:
    """The pair ``(i, j)``, ``i < j``, of edges of ``ring`` that meet (as
    :func:`planar.ring_self_crossings` has it) that comes first along the ring: the smallest
    ``j`` (the first edge that runs into an earlier one), then the smallest ``i``; ``None``
    when the ring is simple. ``ring`` must not visit a point twice (check that first).
    """
    n = len(ring)
    folds = [(min(i, (i + 1) % n), max(i, (i + 1) % n)) for i in fold_backs(ring).tolist()]
    first_fold = min(folds, key=lambda p: (p[1], p[0])) if folds else None
    segs = _segments([ring])
    # Below the first fold-back the sweep's precondition holds; beyond it the fold is the answer.
    limit = n - 1 if first_fold is None else first_fold[1] - 1
    j = _first_key(segs, segs["index"], limit)
    if j is None and first_fold is None:
        return None
    # Edge j (or the fold's later edge) meets no edge before it but those it is paired with.
    j = first_fold[1] if j is None else j
    partners = np.flatnonzero(_meets_edge(segs, np.arange(j), j))
    pairs = [(int(i), int(j)) for i in partners[:1]] + ([first_fold] if first_fold else [])
    if not pairs:  # only if rounding in the sweep's order hid a pair below j: name one found
        found = _meeting_pairs(_subset(segs, segs["index"] <= j))
        pairs = [(int(min(p)), int(max(p))) for p in found.tolist()]
    return min(pairs, key=lambda p: (p[1], p[0]))


def self_crossing_rings(rings: list[np.ndarray]) -> np.ndarray:
    """For every ring, whether :func:`self_crossing` would find a pair: one sweep for all.

    Rings must not visit a point twice. Each ring is swept as if alone (``group``).
    """
    segs = _segments(rings)
    flags = np.zeros(len(rings), dtype=bool)
    flags[segs["ring"][_folds(segs)]] = True
    clean = ~flags[segs["ring"]]
    sub = _subset(segs, clean)
    pairs = _meeting_pairs(sub, group=sub["ring"], every=True)
    if len(pairs):
        flags[sub["ring"][pairs[:, 0]]] = True
    return flags


def any_meeting(rings: list[np.ndarray]) -> bool:
    """Whether any two edges of ``rings`` meet: within a ring (non-consecutive edges, or a fold
    back), or of two rings (a shared vertex included). Rings must not visit a point twice."""
    segs = _segments(rings)
    if _folds(segs).any():
        return True
    order = np.arange(len(segs["a"]))
    return _first_key(segs, order, len(order) - 1, locate=False) is not None


def first_ring_meeting(
    fixed: np.ndarray, rings: list[np.ndarray], limit: int | None = None
) -> int | None:
    """The smallest ``k`` such that ring ``fixed`` and ``rings[0..k]`` have two edges of
    different rings that meet, looking only at ``k <= limit``; ``None`` if there is none.

    Every ring must be simple on its own (:func:`self_crossing` found nothing).
    """
    if not rings:
        return None
    segs = _segments([fixed, *rings])
    key = segs["ring"] - 1  # the fixed ring's edges have key -1: always included
    return _first_key(segs, key, len(rings) - 1 if limit is None else limit)


def first_edge_meeting(ring: np.ndarray, other: np.ndarray) -> tuple[int, int] | None:
    """The pair ``(i, j)`` with the smallest ``i`` (then ``j``) where edge ``i`` of ``ring``
    meets edge ``j`` of ``other`` (:func:`planar.ring_crossings`' first pair); both simple."""
    segs = _segments([ring, other])
    key = np.where(segs["ring"] == 0, segs["index"], -1)
    i = _first_key(segs, key, len(ring) - 1)
    if i is None:
        return None
    hits = np.flatnonzero(_meets_edge(segs, np.arange(len(ring), len(segs["a"])), int(i)))
    if not len(hits):  # only if rounding in the sweep's order hid a pair below i
        found = _meeting_pairs(_subset(segs, key <= i))  # edges 0..i of ring, then other's
        return min((int(min(p)), int(max(p)) - int(i) - 1) for p in found.tolist())
    return int(i), int(hits[0])


def first_point_outside(points: np.ndarray, ring: np.ndarray) -> int | None:
    """The index of the first of ``points`` not strictly inside ``ring``, or ``None``."""
    import shapely

    poly = shapely.Polygon(ring)
    shapely.prepare(poly)
    inside = shapely.contains_xy(poly, points[:, 0], points[:, 1])
    outside = np.flatnonzero(~inside)
    return int(outside[0]) if len(outside) else None


def nested_pairs(rings: list[np.ndarray], limit: int) -> tuple[int, int] | None:
    """Among ``rings[0..limit]``, which must not meet each other, the pair ``(m, k)``, ``m < k``,
    of which one lies inside the other with the smallest ``k`` (then ``m``), or ``None``.

    A ring inside another has its first vertex inside it; the rings' vertices are tested in
    index order, in chunks that grow while nothing is found, so that many nested rings (each a
    hit for every ring around it) cost memory for the chunk only.
    """
    import shapely

    rings = rings[: limit + 1]
    if len(rings) < 2:
        return None
    sizes = [len(r) for r in rings]
    polys = shapely.polygons(
        shapely.linearrings(np.concatenate(rings), indices=np.repeat(np.arange(len(rings)), sizes))
    )
    tree = shapely.STRtree(polys)
    firsts = shapely.points(np.array([r[0] for r in rings]))
    best: tuple[int, int] | None = None
    start, size = 0, 8
    while start < len(rings) and (best is None or start < best[1]):
        stop = min(len(rings), start + size)
        inner, outer = tree.query(firsts[start:stop], predicate="within")
        inner = inner + start
        if len(inner):
            m, k = np.minimum(inner, outer), np.maximum(inner, outer)
            pick = np.lexsort((m, k))[0]
            if best is None or (k[pick], m[pick]) < (best[1], best[0]):
                best = (int(m[pick]), int(k[pick]))
        # Grow the chunk while its hits stay few: nested rings give one hit per enclosing ring.
        size = min(size * 2, 1 << 14) if len(inner) < (1 << 16) else max(size // 4, 1)
        start = stop
    return best


# ---------------------------------------------------------------------------------------------
# Searches over prefixes


def _first_key(
    segs: dict[str, np.ndarray], key: np.ndarray, limit: int, locate: bool = True
) -> int | None:
    """The smallest ``k <= limit`` such that the edges with ``key <= k`` include two that meet
    (:func:`_meeting_pairs`), or ``None``; with ``locate=False`` any ``k`` that has a meeting.

    Edges of negative key are always included and must not meet each other. The first
    :data:`_FIRST_PROBE` keys are swept first, so an outline that meets itself early (a
    scribble) is settled on a small part of it, then all of them. Every pair found bounds the
    answer by its larger key, so a single meeting costs a sweep or two more; at worst the
    search is a binary search (log n sweeps).
    """
    if limit < 0:
        return None
    lo, probe = -1, min(limit, _FIRST_PROBE - 1)  # nothing meets with key <= lo
    while True:
        mask = key <= probe
        pairs = _meeting_pairs(_subset(segs, mask))
        if len(pairs):
            hi = _bound(key[mask], pairs)
            break
        if probe >= limit:
            return None
        lo, probe = probe, limit
    first = True  # a single meeting is confirmed by the prefix just below it
    while locate and hi - lo > 1:
        probe, first = (hi - 1 if first else (lo + hi) // 2), False
        mask = key <= probe
        pairs = _meeting_pairs(_subset(segs, mask))
        if len(pairs):
            hi = _bound(key[mask], pairs)
        else:
            lo = probe
    return hi


def _bound(keys: np.ndarray, pairs: np.ndarray) -> int:
    return int(np.maximum(keys[pairs[:, 0]], keys[pairs[:, 1]]).min())


def _meets_edge(segs: dict[str, np.ndarray], others: np.ndarray, e: int) -> np.ndarray:
    """Which of the edges ``others`` meet edge ``e`` (adjacent edges excused), exactly."""
    a, b = segs["a"], segs["b"]
    hit = planar.segments_cross(a[others], b[others], a[e][None], b[e][None])
    return hit & ~_adjacent(segs, others, np.full(len(others), e))


def _adjacent(segs: dict[str, np.ndarray], p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Whether edges ``p`` and ``q`` are the same edge or consecutive edges of one ring."""
    step = (segs["index"][p] - segs["index"][q]) % segs["size"][p]
    same_ring = segs["ring"][p] == segs["ring"][q]
    return same_ring & ((step == 0) | (step == 1) | (step == segs["size"][p] - 1))


# ---------------------------------------------------------------------------------------------
# The sweep


def _meeting_pairs(
    segs: dict[str, np.ndarray], group: np.ndarray | None = None, every: bool = False
) -> np.ndarray:
    """Pairs (rows of positions into ``segs``) of non-adjacent edges that meet: empty exactly
    when no two meet (module docstring). With ``group``, only edges of one group are compared.

    The candidates come in batches (the vertices shared by rings, vertical edges, then one
    level of the segment tree at a time, so that memory stays O(n)), and the pairs returned are
    those of the first batch that has any: enough to say that some meet, and to bound where.
    With ``every``, those of all batches: then every group that has a meeting has a pair.
    """
    m = len(segs["a"])
    if m < 2:
        return np.zeros((0, 2), dtype=np.int64)
    group = np.zeros(m, dtype=np.int64) if group is None else np.asarray(group, dtype=np.int64)
    batches = [_shared_vertices(segs, group), _vertical_overlaps(segs, group)]
    found = [np.zeros((0, 2), dtype=np.int64)]
    for cand in itertools.chain(batches, _tree_candidates(segs, group)):
        if len(cand):
            found.append(_confirmed(segs, cand))
            if len(found[-1]) and not every:
                break
    return np.concatenate(found)


def _confirmed(segs: dict[str, np.ndarray], cand: np.ndarray) -> np.ndarray:
    """The candidate pairs (rows) of distinct, non-adjacent edges that meet, each once."""
    m = len(segs["a"])
    lo, hi = np.minimum(cand[:, 0], cand[:, 1]), np.maximum(cand[:, 0], cand[:, 1])
    key = _sorted_unique(lo * m + hi)
    cand = np.stack((key // m, key % m), axis=1)
    cand = cand[~_adjacent(segs, cand[:, 0], cand[:, 1])]
    a, b = segs["a"], segs["b"]
    hit = np.zeros(len(cand), dtype=bool)
    for s in range(0, len(cand), _BLOCK):  # blocks: each pair gathers four points
        p, q = cand[s : s + _BLOCK, 0], cand[s : s + _BLOCK, 1]
        hit[s : s + _BLOCK] = _segments_cross(a[p], b[p], a[q], b[q])
    return cand[hit]


def _segments_cross(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """:func:`planar.segments_cross` (no tolerance), bit for bit, at a fraction of the cost on
    millions of pairs: with no orientation exactly zero only its proper-crossing term can hold,
    so the full test runs on the pairs that have one."""
    ab, cd = b - a, d - c
    o1 = planar.cross2(ab, c - a)
    o2 = planar.cross2(ab, d - a)
    o3 = planar.cross2(cd, a - c)
    o4 = planar.cross2(cd, b - c)
    degenerate = (o1 == 0) | (o2 == 0) | (o3 == 0) | (o4 == 0)
    boxes = np.all(
        (np.minimum(a, b) <= np.maximum(c, d)) & (np.minimum(c, d) <= np.maximum(a, b)), axis=-1
    )
    out = ((o1 > 0) != (o2 > 0)) & ((o3 > 0) != (o4 > 0)) & boxes & ~degenerate
    k = np.flatnonzero(degenerate)
    out[k] = planar.segments_cross(a[k], b[k], c[k], d[k])
    return out


def _shared_vertices(segs: dict[str, np.ndarray], group: np.ndarray) -> np.ndarray:
    """Edges of different rings with an endpoint in common (two segments that start at one
    slab boundary and leave it on opposite sides share no slab, so the tree cannot see them)."""
    m = len(segs["a"])
    pts = np.concatenate((segs["a"], segs["b"]))
    owner = np.concatenate((np.arange(m), np.arange(m)))
    ring = segs["ring"][owner]
    grp = group[owner]
    order = np.lexsort((ring, pts[:, 1], pts[:, 0], grp))
    p, o, r, g = pts[order], owner[order], ring[order], grp[order]
    same = (p[1:] == p[:-1]).all(axis=1) & (r[1:] != r[:-1]) & (g[1:] == g[:-1])
    return np.stack((o[:-1][same], o[1:][same]), axis=1)


def _vertical_overlaps(segs: dict[str, np.ndarray], group: np.ndarray) -> np.ndarray:
    """Vertical edges on one line whose y-ranges touch: each against the earlier one (in order
    of lower end) that reaches highest."""
    a, b = segs["a"], segs["b"]
    vert = np.flatnonzero(a[:, 0] == b[:, 0])
    if len(vert) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    x = a[vert, 0]
    ylo = np.minimum(a[vert, 1], b[vert, 1])
    yhi = np.maximum(a[vert, 1], b[vert, 1])
    g = group[vert]
    order = np.lexsort((yhi, ylo, x, g))
    vert, x, ylo, yhi, g = vert[order], x[order], ylo[order], yhi[order], g[order]
    line = np.concatenate(([True], (x[1:] != x[:-1]) | (g[1:] != g[:-1])))
    line_id = np.cumsum(line) - 1
    # Running maximum of yhi within each line, with the position holding it: ranks of yhi,
    # offset by line so that one maximum.accumulate never reaches back into an earlier line.
    by_hi = np.argsort(yhi, kind="stable")
    rank = np.empty(len(vert), dtype=np.int64)
    rank[by_hi] = np.arange(len(vert))
    running = np.maximum.accumulate(line_id * len(vert) + rank)
    best = by_hi[running - line_id * len(vert)]
    hit = np.flatnonzero(~line)
    hit = hit[ylo[hit] <= yhi[best[hit - 1]]]
    return np.stack((vert[best[hit - 1]], vert[hit]), axis=1)


def _tree_candidates(segs: dict[str, np.ndarray], group: np.ndarray) -> Iterator[np.ndarray]:
    """Candidate pairs of the segment tree (module docstring), one level at a time: at a level
    an edge is the strand of at most two nodes and a piece in at most two, and pieces are only
    tested against strands of their own node."""
    a, b = segs["a"], segs["b"]
    m = len(a)
    left = np.where((a[:, 0] <= b[:, 0])[:, None], a, b)
    right = np.where((a[:, 0] <= b[:, 0])[:, None], b, a)
    # Slab boundaries: distinct (group, x); groups never share a slab.
    gs = np.concatenate((group, group))
    xs = np.concatenate((left[:, 0], right[:, 0]))
    order = np.lexsort((xs, gs))
    new = np.concatenate(
        ([True], (xs[order][1:] != xs[order][:-1]) | (gs[order][1:] != gs[order][:-1]))
    )
    inverse = np.empty(2 * m, dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    li, ri = inverse[:m], inverse[m:]
    bx = xs[order][new]
    n_slabs = len(bx) - 1
    if n_slabs < 1:
        return
    levels = max(1, int(np.ceil(np.log2(n_slabs))))
    size = 1 << levels
    # A non-vertical edge meets a strand inside a slab that both span, or at a vertex they
    # share (found apart): only nodes over its open x-range matter to its pieces. A vertical
    # edge stands on a slab boundary and matters to the nodes on either side. At each depth
    # those are the nodes over its first and last leaf (the ones between it spans).
    vertical = li == ri
    lo_leaf, hi_leaf = li - vertical, np.where(vertical, li, ri - 1)
    lo_ok, hi_ok = lo_leaf >= 0, hi_leaf < n_slabs
    # Canonical nodes of every non-vertical edge, bottom-up: one tree level per round.
    seg_ids = np.flatnonzero(li < ri)
    lo, hi = li[seg_ids] + size, ri[seg_ids] + size
    for depth in range(levels, -1, -1):
        take_lo = (lo & 1) == 1
        take_hi = (hi & 1) == 1
        hi = hi - take_hi
        node = np.concatenate((lo[take_lo], hi[take_hi]))
        seg = np.concatenate((seg_ids[take_lo], seg_ids[take_hi]))
        lo = lo + take_lo
        lo, hi = lo >> 1, hi >> 1
        alive = lo < hi
        seg_ids, lo, hi = seg_ids[alive], lo[alive], hi[alive]
        if len(node):
            leaves = (lo_leaf, hi_leaf, lo_ok, hi_ok, li, ri)
            yield from _level_candidates(left, right, bx, n_slabs, levels, depth, node, seg, leaves)
        if not len(seg_ids):  # no strands above: no pieces to test there either
            return


def _level_candidates(
    left: np.ndarray,
    right: np.ndarray,
    bx: np.ndarray,
    n_slabs: int,
    levels: int,
    depth: int,
    node: np.ndarray,
    seg: np.ndarray,
    leaves: tuple[np.ndarray, ...],
) -> Iterator[np.ndarray]:
    """The candidates of one level: strands that are neighbours in a node's left-side order,
    then every piece against the strands beside its ends."""
    shift = levels - depth
    span = 1 << shift
    first_leaf = (node - (1 << depth)) * span
    x0 = bx[first_leaf]
    y0 = _y_at(left[seg], right[seg], x0)
    slope = (right[seg, 1] - left[seg, 1]) / (right[seg, 0] - left[seg, 0])
    # Neighbours in the order just inside each node's left side (bottom to top; kept for the
    # pieces' binary search). Two strands that meet anywhere in the closed slab, its right side
    # included, leave a meeting pair among these: a strand between them in that order meets
    # one of them before (a point is a vertex of two edges at most).
    by_left = np.lexsort((slope, y0, node))
    node, strands = node[by_left], seg[by_left]
    same = node[1:] == node[:-1]
    yield np.stack((strands[:-1][same], strands[1:][same]), axis=1)
    local = node - (1 << depth)
    count = np.bincount(local, minlength=1 << depth)
    start = np.concatenate(([0], np.cumsum(count)[:-1]))
    lo_leaf, hi_leaf, lo_ok, hi_ok, li, ri = leaves
    a, b = lo_leaf >> shift, hi_leaf >> shift
    pieces, owners = [], []
    for over, ok in ((a, lo_ok), (b, hi_ok & ((a != b) | ~lo_ok))):
        s = np.flatnonzero(ok)
        nd = over[s]
        covered = (li[s] <= nd << shift) & ((nd + 1) << shift <= ri[s])
        keep = ~covered & (count[nd] > 0)
        pieces.append(nd[keep])
        owners.append(s[keep])
    nd_all = np.concatenate(pieces)
    seg_all = np.concatenate(owners)
    # Per strand, its left end and direction: the binary search's only data.
    d = (right - left)[strands]
    lines = (left[strands, 0], left[strands, 1], d[:, 0].copy(), d[:, 1].copy())
    for k in range(0, len(nd_all), _BLOCK):  # blocks: a piece's search holds a dozen arrays
        nd, seg = nd_all[k : k + _BLOCK], seg_all[k : k + _BLOCK]
        x0 = bx[nd << shift]
        x1 = bx[np.minimum((nd + 1) << shift, n_slabs)]
        # The piece's ends: the edge clipped to the node's closed slab (a vertical edge: its
        # ends).
        vertical = left[seg, 0] == right[seg, 0]
        qx1 = np.maximum(left[seg, 0], x0)
        qx2 = np.minimum(right[seg, 0], x1)
        q1 = np.stack((qx1, _y_at(left[seg], right[seg], qx1)), axis=1)
        q2 = np.stack((qx2, _y_at(left[seg], right[seg], qx2)), axis=1)
        q1[vertical], q2[vertical] = left[seg[vertical]], right[seg[vertical]]
        lo_n, hi_n = start[nd], start[nd] + count[nd]
        r1 = _rank(q1, q2, lo_n, hi_n, lines)
        r2 = _rank(q2, q1, lo_n, hi_n, lines)
        # Between the same two strands at both ends, those two are all it can touch;
        # otherwise it crosses the first strand above its lower end, a neighbour of one end or
        # the other.
        apart = r1 != r2
        out = []
        for r, wanted in ((r1 - 1, True), (r1, True), (r2 - 1, apart), (r2, apart)):
            ok = (r >= lo_n) & (r < hi_n) & wanted
            out.append(np.stack((seg[ok], strands[r[ok]]), axis=1))
        yield np.concatenate(out)


def _rank(
    q: np.ndarray,
    toward: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    lines: tuple[np.ndarray, ...],
) -> np.ndarray:
    """For every piece end ``q``, the position of the first strand above it among the strands
    ``lo..hi-1`` of its node (sorted bottom to top; ``lines``: their left ends' x, y and their
    directions' x, y). A point on a strand's line counts on the side the piece goes
    (``toward``), so an edge that merely ends on its neighbour is placed beside it, not across.
    """
    lx, ly, dx, dy = lines
    lo, hi = lo.copy(), hi.copy()
    qx, qy, tx, ty = q[:, 0], q[:, 1], toward[:, 0], toward[:, 1]
    # A fixed number of halvings over every end at once: no compaction, whose gathers cost more
    # than the few ends that finish early. (Compiling this would cost every `freemesh check` the
    # second numba needs to start its compiler, more than the search itself.)
    span = int((hi - lo).max()) if len(lo) else 0
    for _ in range(span.bit_length()):
        live = lo < hi
        mid = np.where(live, (lo + hi) >> 1, 0)
        sx, sy, ex, ey = lx[mid], ly[mid], dx[mid], dy[mid]
        side = ex * (qy - sy) - ey * (qx - sx)
        other = ex * (ty - sy) - ey * (tx - sx)
        above = (side > 0) | ((side == 0) & (other > 0))
        lo = np.where(live & above, mid + 1, lo)
        hi = np.where(live & ~above, mid, hi)
    return lo


def _sorted_unique(keys: np.ndarray) -> np.ndarray:
    """``np.unique`` of an integer array by sorting (numpy's hashing unique is many times slower
    on millions of keys)."""
    keys = np.sort(keys)
    return keys[np.concatenate(([True], keys[1:] != keys[:-1]))] if len(keys) else keys


def _depth(node: np.ndarray) -> np.ndarray:
    """Depth of heap-numbered tree nodes (the root is node 1), exactly: floor(log2(node))."""
    return (np.frexp(node.astype(np.float64))[1] - 1).astype(np.int64)


def _y_at(left: np.ndarray, right: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The y of non-vertical edges at ``x`` (within their x-range), exact at their ends."""
    dx = right[:, 0] - left[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (x - left[:, 0]) / dx
        y = left[:, 1] + t * (right[:, 1] - left[:, 1])
    y = np.where(x == right[:, 0], right[:, 1], y)
    return np.where(x == left[:, 0], left[:, 1], y)
