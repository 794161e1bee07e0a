"""Outlines resampled at a size along their own path (CONTRACTS.md, "Geometry files", ``--size``).

Conventions are those of :mod:`freemesh.geom.planar`: points are ``float64`` ``(x, y)`` in y-up
axes, a ring is a cyclic sequence of distinct points whose closing edge is implicit. Nothing
here depends on a ring's orientation: every ring keeps the direction it is given in (outer
rings and holes alike), and only its first point may change (it starts at a node).

The input is a *network*: shared point coordinates and, per part (one polygon; several for
regions), its rings as indices into them, the parts already noded against each other
(:func:`freemesh.geom.regions.conforming_regions`), so that a border two parts share is the
same sequence of points in both. The network's segments form *chains*: maximal paths between
*junctions* (points where regions meet: a point on other than two distinct segments, T-junctions
and triple points included), or closed loops (a ring that meets nothing). Each chain is
resampled once, so both sides of a shared border get the same nodes, bitwise.

Which given points stay nodes (``kept``): the junctions; on a loop, one anchor (where it turns
most); and the *corners*: points where the outline turns by more than the feature angle both at
the point itself (between its two given segments) and over the scale of the local size ``h``
(between the chords to the outline's points ``h / 2`` back and ahead along the path, not
reaching past another kept point), no two kept points closer than ``h / 4`` along the path. The
second test is what tells a corner from noise: a scanned contour's pixel steps or a GIS
outline's jitter turn sharply at every point but not over the size. Between kept points the
path is a *curve*, cut into ``n = round(integral of ds / h(s))`` segments (at least one), its
nodes placed at equal steps of that integral, each exactly on the given polyline (a point of one
of its segments): a chord between two nodes stays within its sagitta of the path, so the area
changes by no more than that, and no corner of the outline is cut off.

The local size ``h(s)``, sampled along every chain at a quarter of the size: the size (at most
``size_max``), smaller where the path curves (``SEGMENTS_PER_TURN`` segments per turn of the
chords' direction over half a size) and where the outline comes close to itself (the *local
feature size*: the distance to a sample of the same part's boundary that is either on another
of its rings or more than twice as far away along the path as it is across, found with an
STRtree: a neck, a thin wedge, a hole next to the outer ring), never below ``size_min``, then
graded (``h`` grows by at most :data:`freemesh.geom.local_size.GRADING` per unit distance)
so that elements change size smoothly. The segment counts of all curves are made even per
part as the spanning tree of :func:`freemesh.geom.regions.parity_increments` chooses.

Last, the chords of all curves are checked with an STRtree: where two cross (a hole next to the
outer ring, a wiggle folding back within a chord), the given point farthest from each crossing
chord becomes a kept point and the curves are counted again; at worst every given point is kept,
which is the outline as given, valid. So every ring stays simple and no two cross.
"""

from __future__ import annotations

import bisect
import itertools
from dataclasses import dataclass

import numpy as np

from freemesh.errors import DomainError
from freemesh.geom.discretise import (
    MAX_BOUNDARY_SEGMENTS,
    MAX_ELEMENTS,
    Sizing,
    _about,
    _flag,
    extra_segment_cost,
)
from freemesh.geom.local_size import (
    MAX_SAMPLES,
    SAMPLES_PER_SIZE,
    Chain,
    feature_sizes,
    graded,
    local_sizes,
    sample,
    turns,
)

#: Rounds of the crossing repair before every given point of the crossing chains is kept.
REPAIR_ROUNDS = 40


def resample_rings(rings: list[np.ndarray], sizing: Sizing, what: str = "the domain") -> list:
    """One polygon's rings (``(n, 2)`` arrays, any orientation) resampled at ``sizing``
    (module docstring); each ring keeps its direction. The total count of segments is even."""
    rings = [np.asarray(r, dtype=np.float64) for r in rings]
    points = np.concatenate(rings)
    starts = np.cumsum([0] + [len(r) for r in rings])
    ids = [np.arange(a, b) for a, b in itertools.pairwise(starts)]
    return resample_network(points, [ids], sizing, what)[0]


def resample_network(
    points: np.ndarray, parts: list[list[np.ndarray]], sizing: Sizing, what: str = "the domain"
) -> list[list[np.ndarray]]:
    """Every part's rings (point indices into ``points``) resampled at ``sizing`` (module
    docstring), as coordinate arrays, each ring in its given direction starting at a node.
    Every part's total count of segments is even, and points its parts share are the same
    floats in each. Refused (:class:`~freemesh.errors.DomainError`) before any node is placed
    when the counts come to more than the bounds of :mod:`freemesh.geom.discretise`."""
    points = np.asarray(points, dtype=np.float64)
    chains, uses = _chains(points, parts)
    h_max = sizing.straight
    total = sum(c.length for c in chains)
    spacing = max(h_max / SAMPLES_PER_SIZE, total / MAX_SAMPLES)
    sample(chains, spacing)
    lfs = feature_sizes(chains, uses, h_max)
    low = min(sizing.low, sizing.high)
    for c in chains:
        c.kept = _corners(c, sizing, np.clip(lfs[c.sample_ids], low, h_max))
    h = local_sizes(chains, sizing, lfs)
    graded(chains, h, h_max)
    for c in chains:
        c.h = h[c.sample_ids]
        mid = 0.5 * (1.0 / c.h[1:] + 1.0 / c.h[:-1])
        c.integral = np.concatenate(([0.0], np.cumsum(mid * np.diff(c.samples))))
    area = _area(points, parts)
    for _ in range(REPAIR_ROUNDS + 1):
        curves = _curves(chains, uses, len(parts))
        _check_bounds(curves, area, sizing, what)
        nodes = _place(chains, curves, len(points))
        crossing = _crossing_chords(nodes)
        if not len(crossing):
            return _assemble(chains, uses, curves, nodes)
        if not _split_crossing(chains, curves, nodes, crossing):
            break
    # Every given point of the chains that still cross kept: the outline as given, which the
    # loader validated, so nothing crosses (a safety net; the rounds above settle it).
    for q in {curves[k].chain for k in np.unique(crossing[:, 0])}:
        chains[q].kept = np.arange(len(chains[q].ids))
    curves = _curves(chains, uses, len(parts))
    _check_bounds(curves, area, sizing, what)
    return _assemble(chains, uses, curves, _place(chains, curves, len(points)))


# ---------------------------------------------------------------------------------------------
# The network's chains


def _chains(
    points: np.ndarray, parts: list[list[np.ndarray]]
) -> tuple[list[Chain], list[list[list[tuple[int, bool]]]]]:
    """The chains of the network, and every part's rings as ``(chain, forward)`` lists.

    A chain's points are in a canonical order that does not depend on which ring walks it
    (from the end whose first segment has the smaller segment number; a loop from its
    anchor), so the two parts along a border see one chain."""
    rings = [np.asarray(r, dtype=np.int64) for part in parts for r in part]
    a = np.concatenate(rings)
    b = np.concatenate([np.roll(r, -1) for r in rings])
    keys = np.minimum(a, b) * len(points) + np.maximum(a, b)
    uniq, seg = np.unique(keys, return_inverse=True)
    seg = seg.reshape(-1)
    ends = np.stack((uniq // len(points), uniq % len(points)), axis=1)
    degree = np.bincount(ends.ravel(), minlength=len(points))
    junction = degree != 2
    chains: list[Chain] = []
    key_of: dict[int, int] = {}
    uses: list[list[list[tuple[int, bool]]]] = []
    at = 0
    for p, part in enumerate(parts):
        part_uses = []
        for r in part:
            r = np.asarray(r, dtype=np.int64)
            n = len(r)
            ring_seg = seg[at : at + n]
            at += n
            part_uses.append(_ring_chains(points, r, ring_seg, junction, chains, key_of, p))
        uses.append(part_uses)
    return chains, uses


def _ring_chains(
    points: np.ndarray,
    r: np.ndarray,
    ring_seg: np.ndarray,
    junction: np.ndarray,
    chains: list[Chain],
    key_of: dict[int, int],
    part: int,
) -> list[tuple[int, bool]]:
    """The ``(chain, forward)`` uses of one ring (point indices ``r``, segment numbers
    ``ring_seg``: segment ``i`` from ``r[i]`` to ``r[i + 1]``), new chains appended."""
    n = len(r)
    where = np.flatnonzero(junction[r])
    if not len(where):  # a loop: its canonical start is where it turns most (the anchor)
        m = int(np.argmin(ring_seg))
        key = int(ring_seg[m])
        forward = bool(r[m] < r[(m + 1) % n])
        if key not in key_of:
            seq = np.roll(r, -m) if forward else np.roll(r[::-1], -((n - 2 - m) % n))
            key_of[key] = len(chains)
            chains.append(_loop(points, seq))
        c = key_of[key]
        chains[c].owners.append(part)
        return [(c, forward)]
    out = []
    bounds = [*where.tolist(), int(where[0]) + n]
    for j0, j1 in itertools.pairwise(bounds):
        piece = r[np.arange(j0, j1 + 1) % n]
        first, last = int(ring_seg[j0 % n]), int(ring_seg[(j1 - 1) % n])
        forward = first < last or (first == last and piece[0] < piece[-1])
        key = min(first, last)
        if key not in key_of:
            seq = piece if forward else piece[::-1]
            key_of[key] = len(chains)
            chains.append(_chain(points, seq))
        c = key_of[key]
        chains[c].owners.append(part)
        out.append((c, bool(forward)))
    return out


def _chain(points: np.ndarray, seq: np.ndarray) -> Chain:
    xy = points[seq]
    s = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))))
    return Chain(ids=seq, xy=xy, s=s)


def _loop(points: np.ndarray, seq: np.ndarray) -> Chain:
    """A closed ring as a chain from its anchor round to it: the point where it turns most,
    both at the point and over a quarter of its length (on a smooth ring any point does:
    the first of those that turn most)."""
    closed = _chain(points, np.append(seq, seq[0]))
    ring = closed.xy[:-1]
    local = turns(ring, np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0))
    reach = closed.length / 4.0
    t = closed.s[:-1]
    back = closed.at(np.mod(t - reach, closed.length))
    ahead = closed.at(np.mod(t + reach, closed.length))
    wide = turns(closed.xy[:-1], back, ahead)
    score = np.round(np.minimum(local, wide), 9)  # ties (a regular ring) to the first
    k = int(np.argmax(score))
    return _chain(points, np.append(np.roll(seq, -k), seq[k]))


def _corners(c: Chain, sizing: Sizing, h: np.ndarray) -> np.ndarray:
    """The kept points of a chain (indices into its points, sorted): its two ends and its
    corners (module docstring), ``h`` the local size at its samples."""
    m = len(c.ids) - 1
    ends = [0, m]
    if m < 2:
        return np.array(ends)
    inner = np.arange(1, m)
    local = turns(c.xy[inner], c.xy[inner - 1], c.xy[inner + 1])
    fa = sizing.feature_angle
    cand = inner[local > fa]
    if not len(cand):
        return np.array(ends)
    reach = np.interp(c.s[cand], c.samples, h)
    t = c.s[cand]
    wide = turns(c.xy[cand], c.at(t - reach), c.at(t + reach))
    keep = wide > fa
    cand, reach, wide = cand[keep], reach[keep], wide[keep]
    order = np.lexsort((cand, -wide))
    accepted = [0.0, c.length]
    kept = list(ends)
    for k in order.tolist():
        i, r, at = int(cand[k]), float(reach[k]), float(c.s[cand[k]])
        j = bisect.bisect_left(accepted, at)
        before, after = accepted[j - 1], accepted[j]
        if at - before < 0.5 * r or after - at < 0.5 * r:
            continue
        # The turn again with the chords stopping at the kept points on either side: a point
        # near a corner already kept must turn by itself, not by that corner.
        back, ahead = c.at(np.array([max(before, at - r), min(after, at + r)]))
        if turns(c.xy[i], back, ahead) > fa:
            accepted.insert(j, at)
            kept.append(i)
    return np.unique(kept)


# ---------------------------------------------------------------------------------------------
# Curves, counts and nodes


@dataclass
class _Curve:
    chain: int
    first: int  # index into the chain's points of its first kept point
    last: int  # ... and of the next
    count: int = 1


def _curves(
    chains: list[Chain], uses: list[list[list[tuple[int, bool]]]], n_parts: int
) -> list[_Curve]:
    """The curves between consecutive kept points, their segment counts ``round(integral of
    ds / h)`` (at least one; a ring at least four in all) made even per part."""
    from freemesh.geom.regions import parity_increments

    curves, by_chain = [], []
    for q, c in enumerate(chains):
        start = len(curves)
        for a, b in zip(c.kept[:-1].tolist(), c.kept[1:].tolist(), strict=True):
            curves.append(_Curve(q, a, b))
        by_chain.append(range(start, len(curves)))
    amount = np.array([_integral(chains[q.chain], q) for q in curves])
    counts = np.maximum(1, np.rint(amount)).astype(np.int64)
    for part in uses:  # a ring of fewer than four segments is no ring a quad mesh can border
        for ring_uses in part:
            mine = [k for c, _ in ring_uses for k in by_chain[c]]
            while counts[mine].sum() < 4:
                counts[max(mine, key=lambda k: amount[k] / counts[k])] += 1
    owners = [tuple(chains[q.chain].owners) for q in curves]
    lengths = np.array([chains[q.chain].s[q.last] - chains[q.chain].s[q.first] for q in curves])
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = np.where(amount > 0, lengths / amount, np.inf)
    counts = parity_increments(counts, owners, extra_segment_cost(lengths, counts, mean), n_parts)
    for q, n in zip(curves, counts.tolist(), strict=True):
        q.count = int(n)
    return curves


def _integral(c: Chain, q: _Curve) -> float:
    a, b = c.s[q.first], c.s[q.last]
    return float(np.interp(b, c.samples, c.integral) - np.interp(a, c.samples, c.integral))


@dataclass
class _Nodes:
    """A curve's ``count + 1`` nodes: arc lengths along its chain, coordinates, and numbers
    (a kept point's is its network point index, shared by every curve that ends there)."""

    t: np.ndarray
    xy: np.ndarray
    ids: np.ndarray


def _place(chains: list[Chain], curves: list[_Curve], n_points: int) -> list[_Nodes]:
    """Every curve's nodes at equal steps of the integral of ``ds / h`` between its kept ends,
    which are the given points themselves."""
    out, fresh = [], n_points
    for q in curves:
        c = chains[q.chain]
        a, b = c.s[q.first], c.s[q.last]
        fa, fb = np.interp([a, b], c.samples, c.integral)
        steps = fa + (fb - fa) * np.arange(1, q.count) / q.count
        t = np.concatenate(([a], np.clip(np.interp(steps, c.integral, c.samples), a, b), [b]))
        xy = c.at(t)
        xy[0], xy[-1] = c.xy[q.first], c.xy[q.last]
        ids = np.concatenate(([c.ids[q.first]], np.arange(fresh, fresh + q.count - 1),
                              [c.ids[q.last]]))  # fmt: skip
        fresh += q.count - 1
        out.append(_Nodes(t, xy, ids))
    return out


def _check_bounds(curves: list[_Curve], area: float, sizing: Sizing, what: str) -> None:
    """The bounds of :func:`freemesh.geom.discretise.check_estimate` on the counts themselves
    (the outline's thin parts and curves make more than the estimate before work), before any
    node is placed."""
    segments = float(sum(q.count for q in curves))
    h = sizing.straight
    elements = area / h / h + segments
    if segments > MAX_BOUNDARY_SEGMENTS or elements > MAX_ELEMENTS:
        raise DomainError(
            f"{_flag(sizing)} resamples {what} into {_about(segments)} boundary segments "
            f"({_about(elements)} elements; its thin parts need small ones); more than "
            f"{MAX_BOUNDARY_SEGMENTS:,} segments or {MAX_ELEMENTS:,} elements is refused"
        )


def _area(points: np.ndarray, parts: list[list[np.ndarray]]) -> float:
    total = 0.0
    for part in parts:
        a = [abs(_shoelace(points[np.asarray(r)])) for r in part]
        total += max(0.0, a[0] - sum(a[1:]))
    return total


def _shoelace(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


# ---------------------------------------------------------------------------------------------
# Crossing chords


def _crossing_chords(nodes: list[_Nodes]) -> np.ndarray:
    """Rows ``(curve, chord)`` (chord ``i`` from node ``i`` to ``i + 1``) of every chord that
    meets another anywhere but at a node both end at: chords that share one node meet only
    there unless they fold onto each other; chords that share both are one chord twice."""
    import shapely

    a = np.concatenate([n.xy[:-1] for n in nodes])
    b = np.concatenate([n.xy[1:] for n in nodes])
    ia = np.concatenate([n.ids[:-1] for n in nodes])
    ib = np.concatenate([n.ids[1:] for n in nodes])
    curve = np.concatenate([np.full(len(n.xy) - 1, k) for k, n in enumerate(nodes)])
    chord = np.concatenate([np.arange(len(n.xy) - 1) for n in nodes])
    lines = shapely.linestrings(np.stack((a, b), axis=1))
    p, q = shapely.STRtree(lines).query(lines, predicate="intersects")
    keep = p < q
    p, q = p[keep], q[keep]
    same_a = (ia[p] == ia[q]) | (ia[p] == ib[q])
    same_b = (ib[p] == ia[q]) | (ib[p] == ib[q])
    one = same_a ^ same_b
    # The shared node x and the chords' other ends u, v: they fold onto each other when u and
    # v lie in one direction from x (a relative 1e-12 is rounding, not a turn).
    x = np.where(same_a[:, None], a[p], b[p])
    u = np.where(same_a[:, None], b[p], a[p])
    v = np.where(((ia[q] == ia[p]) | (ia[q] == ib[p]))[:, None], b[q], a[q])
    du, dv = u - x, v - x
    cross = np.abs(du[:, 0] * dv[:, 1] - du[:, 1] * dv[:, 0])
    scale = np.linalg.norm(du, axis=1) * np.linalg.norm(dv, axis=1)
    folded = (cross <= 1e-12 * scale) & ((du * dv).sum(axis=1) > 0)
    bad = (same_a & same_b) | ~(same_a | same_b) | (one & folded)
    hit = np.unique(np.concatenate((p[bad], q[bad])))
    return np.stack((curve[hit], chord[hit]), axis=1)


def _split_crossing(
    chains: list[Chain], curves: list[_Curve], nodes: list[_Nodes], crossing: np.ndarray
) -> bool:
    """Keep, for every crossing chord, the given point between its ends farthest from it (the
    chord then follows the outline more closely); False when no chord has any."""
    added = False
    for k, i in crossing.tolist():
        c, n = chains[curves[k].chain], nodes[k]
        j0 = int(np.searchsorted(c.s, n.t[i], side="right"))
        j1 = int(np.searchsorted(c.s, n.t[i + 1], side="left"))
        inner = np.arange(j0, j1)
        inner = inner[(inner > 0) & (inner < len(c.ids) - 1)]
        if not len(inner):
            continue
        a, b = n.xy[i], n.xy[i + 1]
        d = b - a
        off = np.abs(d[0] * (c.xy[inner, 1] - a[1]) - d[1] * (c.xy[inner, 0] - a[0]))
        c.kept = np.union1d(c.kept, [inner[int(np.argmax(off))]])
        added = True
    return added


def _assemble(
    chains: list[Chain],
    uses: list[list[list[tuple[int, bool]]]],
    curves: list[_Curve],
    nodes: list[_Nodes],
) -> list[list[np.ndarray]]:
    """Every part's rings as coordinates: the nodes of its chains' curves in the ring's own
    direction, each curve's last node left to the next."""
    by_chain: dict[int, list[int]] = {}
    for k, q in enumerate(curves):
        by_chain.setdefault(q.chain, []).append(k)
    out = []
    for part in uses:
        rings = []
        for ring_uses in part:
            pieces = []
            for c, forward in ring_uses:
                ks = by_chain[c]
                if forward:
                    pieces.extend(nodes[k].xy[:-1] for k in ks)
                else:
                    pieces.extend(nodes[k].xy[::-1][:-1] for k in reversed(ks))
            rings.append(np.concatenate(pieces))
        out.append(rings)
    return out
