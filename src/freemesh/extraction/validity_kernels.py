"""Compiled validity tests of a candidate quad (tests 1-5 of
:func:`freemesh.extraction.rules.check`) and the loops a cut leaves.

Loops are arrays as :mod:`freemesh.extraction.kernels` states them. A candidate quad is
``(4, 2)``, counter-clockwise, listed as its chain (``chain_len`` consecutive loop vertices from
position ``start``) followed by its other corners; ``corner_ids`` are its corners as node ids,
new points as distinct negatives ``-1 - j``.
"""

from __future__ import annotations

import math

import numpy as np

from freemesh.geom.compiled import kernel
from freemesh.geom.planar import quad_convex

TWO_PI = 2.0 * math.pi
#: For the ``edges`` of :func:`check_quad` and the ``near`` of
#: :func:`freemesh.extraction.kernels.snap_position`: every one of the loop's.
ALL = np.full(1, -1, dtype=np.int64)

#: Reasons a candidate is refused, by the code :func:`check_quad` returns (0: valid so far).
REASONS = (
    "",
    "element not strictly convex",
    "element too small",
    "new point outside the remaining region",
    "element leaves a sliver at a junction",
    "element edge crosses the front",
    "new edge too close to the front",
    "new point too close to the front",
    "cut would leave a loop with an odd number of edges",
    "cut would leave a four-vertex loop that is no quad",
    "front too short for the rule",
    "not tested: its quality bound is below the best candidate's reward",
)


@kernel
def _sweep(pts: np.ndarray, pos: int, dx: float, dy: float) -> float:
    """Counter-clockwise angle in ``(0, 2 pi]`` from the edge leaving ``pos`` to (dx, dy)."""
    n = len(pts)
    ax = pts[(pos + 1) % n, 0] - pts[pos, 0]
    ay = pts[(pos + 1) % n, 1] - pts[pos, 1]
    phi = math.atan2(ax * dy - ay * dx, ax * dx + ay * dy)
    return phi + TWO_PI if phi <= 0.0 else phi


@kernel
def corner_remainders(
    pts: np.ndarray,
    ids: np.ndarray,
    angles: np.ndarray,
    start: int,
    chain_len: int,
    q: np.ndarray,
    corner_ids: np.ndarray,
    out: np.ndarray,
) -> int:
    """What the quad leaves of the front's corners where its new edges meet the front (Fig. 15):
    the remaining region's angles there, written to ``out``; their number, or -1 when the quad
    leaves the region at one of its corners (see :func:`freemesh.extraction.rules.check`).

    ``corner_ids`` are the quad's corners as node ids, new points as distinct negatives.
    """
    n = len(pts)
    count = 0
    for j in range(4):
        node = corner_ids[j]
        if node < 0:
            continue
        if j < chain_len:
            pos = (start + j) % n
        else:
            pos, seen = -1, 0
            for t in range(n):
                if ids[t] == node:
                    pos, seen = t, seen + 1
            if seen != 1:
                return -1
        along_next = corner_ids[(j + 1) % 4] == ids[(pos + 1) % n]
        along_prev = corner_ids[(j + 3) % 4] == ids[(pos - 1) % n]
        if along_next and along_prev:
            continue
        width = angles[pos]
        px, py = q[j, 0], q[j, 1]
        if along_next:
            phi_n = 0.0
        else:
            phi_n = _sweep(pts, pos, q[(j + 1) % 4, 0] - px, q[(j + 1) % 4, 1] - py)
        if along_prev:
            phi_p = width
        else:
            phi_p = _sweep(pts, pos, q[(j + 3) % 4, 0] - px, q[(j + 3) % 4, 1] - py)
        if not (0.0 <= phi_n < phi_p <= width):
            return -1
        if not along_next:
            out[count] = phi_n
            count += 1
        if not along_prev:
            out[count] = width - phi_p
            count += 1
    return count


@kernel
def _clearance(
    pts: np.ndarray,
    ids: np.ndarray,
    start: int,
    chain_len: int,
    q: np.ndarray,
    corner_ids: np.ndarray,
    gap: float,
    edges: np.ndarray,
) -> int:
    """Tests 3-4 of :func:`freemesh.extraction.rules.check` against every front edge near the
    quad: no new edge crosses the front, new points and edges keep ``gap`` from it. ``edges``
    are the edges that may be near, in order (:data:`ALL`: every one)."""
    n = len(pts)
    every = len(edges) == 1 and edges[0] < 0
    last = (start + chain_len - 1) % n
    beside_a, beside_b = ids[(start - 1) % n], ids[(last + 1) % n]
    junction_a, junction_b = corner_ids[0], corner_ids[chain_len - 1]
    hi_x = max(q[0, 0], q[1, 0], q[2, 0], q[3, 0]) + gap
    hi_y = max(q[0, 1], q[1, 1], q[2, 1], q[3, 1]) + gap
    lo_x = min(q[0, 0], q[1, 0], q[2, 0], q[3, 0]) - gap
    lo_y = min(q[0, 1], q[1, 1], q[2, 1], q[3, 1]) - gap
    gap2 = gap * gap
    for t in range(n if every else len(edges)):
        e = t if every else edges[t]
        if (e - start) % n < chain_len - 1:
            continue  # chain edges go with the cut
        f = (e + 1) % n
        ax, ay, bx, by = pts[e, 0], pts[e, 1], pts[f, 0], pts[f, 1]
        if min(ax, bx) > hi_x or min(ay, by) > hi_y or max(ax, bx) < lo_x or max(ay, by) < lo_y:
            continue
        ia, ib = ids[e], ids[f]
        a_is_corner = False
        for c in range(4):
            if corner_ids[c] == ia:
                a_is_corner = True
        # New edges run from the last chain vertex through the other corners to the first.
        for j in range(chain_len - 1, 4):
            j2 = (j + 1) % 4
            px, py, rx, ry = q[j, 0], q[j, 1], q[j2, 0], q[j2, 1]
            pid, rid = corner_ids[j], corner_ids[j2]
            ux, uy = rx - px, ry - py
            ulen2 = ux * ux + uy * uy
            dxa, dya = ax - px, ay - py
            if ia != pid and ia != rid and ib != pid and ib != rid:
                o1 = ux * dya - uy * dxa
                o2 = ux * (by - py) - uy * (bx - px)
                if (o1 < 0.0 < o2) or (o2 < 0.0 < o1):
                    vx, vy = bx - ax, by - ay
                    o3 = vy * dxa - vx * dya
                    o4 = vx * (ry - ay) - vy * (rx - ax)
                    if (o3 < 0.0 < o4) or (o4 < 0.0 < o3):
                        return 5
            # Every front vertex that is not a corner keeps its distance from the new edge.
            if not a_is_corner and ia != beside_a and ia != beside_b:
                t = min(max((dxa * ux + dya * uy) / ulen2, 0.0), 1.0)
                ex, ey = dxa - t * ux, dya - t * uy
                if ex * ex + ey * ey < gap2:
                    return 6
        if ia == junction_a or ib == junction_a or ia == junction_b or ib == junction_b:
            continue
        vx, vy = bx - ax, by - ay
        vlen2 = vx * vx + vy * vy
        for j in range(chain_len, 4):
            if corner_ids[j] >= 0:
                continue  # an existing vertex, not a new point
            dxa, dya = q[j, 0] - ax, q[j, 1] - ay
            t = min(max((dxa * vx + dya * vy) / vlen2, 0.0), 1.0) if vlen2 > 0.0 else 0.0
            ex, ey = dxa - t * vx, dya - t * vy
            if ex * ex + ey * ey < gap2:
                return 7
    return 0


@kernel
def check_quad(
    pts: np.ndarray,
    ids: np.ndarray,
    angles: np.ndarray,
    start: int,
    chain_len: int,
    q: np.ndarray,
    corner_ids: np.ndarray,
    min_sine: float,
    min_area: float,
    min_junction: float,
    gap: float,
    remainders: np.ndarray,
    edges: np.ndarray,
) -> int:
    """Tests 1-4 of :func:`freemesh.extraction.rules.check` in that order: the code of the first
    that fails (:data:`REASONS`), 0 when all pass. ``remainders`` receives the junction angles;
    their count is ``remainders[7]`` as a float (-1 when the quad closes its loop whole).
    ``edges``: the front edges that may come near the quad (:data:`ALL`: every one)."""
    n = len(pts)
    remainders[7] = 0.0
    if not quad_convex(q, min_sine):
        return 1
    d02x, d02y = q[0, 0] - q[2, 0], q[0, 1] - q[2, 1]
    d13x, d13y = q[1, 0] - q[3, 0], q[1, 1] - q[3, 1]
    area = 0.5 * (d02x * d13y - d13x * d02y)
    if area < min_area:
        return 2
    if n == chain_len and chain_len == 4:
        remainders[7] = -1.0
        return 0  # the loop itself is the quad: nothing else to hit
    count = corner_remainders(pts, ids, angles, start, chain_len, q, corner_ids, remainders)
    if count < 0:
        return 3
    remainders[7] = count
    for k in range(count):
        if remainders[k] < min_junction:
            return 4
    return _clearance(pts, ids, start, chain_len, q, corner_ids, gap, edges)


@kernel
def split_at_revisits(seq: np.ndarray, revisit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split a cyclic id sequence where a flagged entry revisits an id seen earlier in it; both
    pieces keep the revisited node once, and its flag is spent. Returns the pieces concatenated
    and their lengths, in the order of :meth:`freemesh.extraction.front.Front.remaining_loops`."""
    stack_s = [seq.copy()]
    stack_r = [revisit.copy()]
    out_s = []
    while len(stack_s):
        s = stack_s.pop()
        r = stack_r.pop()
        m = len(s)
        sa, sb = -1, -1
        for j in range(m):
            if not r[j]:
                continue
            for t in range(m):
                if s[t] == s[j] and not r[t]:
                    sa, sb = t, j
                    break
            if sa >= 0:
                break
        if sa < 0:
            out_s.append(s)
            continue
        r = r.copy()
        r[sb] = False
        a, b = min(sa, sb), max(sa, sb)
        stack_s.append(s[a:b].copy())
        stack_r.append(r[a:b].copy())
        stack_s.append(np.concatenate((s[b:], s[:a])))
        stack_r.append(np.concatenate((r[b:], r[:a])))
    lengths = np.empty(len(out_s), dtype=np.int64)
    total = 0
    for k in range(len(out_s)):
        lengths[k] = len(out_s[k])
        total += lengths[k]
    flat = np.empty(total, dtype=np.int64)
    at = 0
    for k in range(len(out_s)):
        flat[at : at + lengths[k]] = out_s[k]
        at += lengths[k]
    return flat, lengths


@kernel
def remaining_loops(
    ids: np.ndarray, start: int, chain_len: int, others: np.ndarray, existing: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The loops a cut leaves (see :meth:`freemesh.extraction.front.Front.remaining_loops`), as
    concatenated ids and lengths; loops of two vertices (an edge walked there and back) are
    dropped. ``others`` are the other corners in quad order (node ids, or negatives for new
    points) and ``existing`` says which are loop vertices."""
    n = len(ids)
    first = (start + chain_len - 1) % n
    m = n - chain_len + 2
    k = len(others)
    seq = np.empty(m + k, dtype=np.int64)
    flags = np.zeros(m + k, dtype=np.bool_)
    for t in range(m):
        seq[t] = ids[(first + t) % n]
    for t in range(k):
        seq[m + t] = others[k - 1 - t]
        flags[m + t] = existing[k - 1 - t]
    flat, lengths = split_at_revisits(seq, flags)
    keep = lengths > 2
    out_len = lengths[keep]
    out = np.empty(out_len.sum(), dtype=np.int64)
    src, dst = 0, 0
    for t in range(len(lengths)):
        if lengths[t] > 2:
            out[dst : dst + lengths[t]] = flat[src : src + lengths[t]]
            dst += lengths[t]
        src += lengths[t]
    return out, out_len


@kernel
def remainder_ok(
    nodes: np.ndarray,
    ids: np.ndarray,
    start: int,
    chain_len: int,
    q: np.ndarray,
    corner_ids: np.ndarray,
    min_sine: float,
) -> int:
    """Test 5 of :func:`freemesh.extraction.rules.check`: 0 if every loop the cut leaves has an
    even number of edges and one left with four vertices is a strictly convex quad; 8 (odd) or
    9 (a four-loop that is no quad) otherwise. ``nodes`` are the front's node coordinates."""
    n = len(ids)
    k = 4 - chain_len
    any_existing = False
    for j in range(k):
        if corner_ids[chain_len + j] >= 0:
            any_existing = True
    if not any_existing and n + 6 - 2 * chain_len != 4:
        return 0  # one loop, its length changed by an even number
    others = corner_ids[chain_len:].copy()
    existing = others >= 0
    flat, lengths = remaining_loops(ids, start, chain_len, others, existing)
    at = 0
    four = np.empty((4, 2))
    for t in range(len(lengths)):
        size = lengths[t]
        if size % 2:
            return 8
        if size == 4:
            for c in range(4):
                node = flat[at + c]
                if node >= 0:
                    four[c, 0], four[c, 1] = nodes[node, 0], nodes[node, 1]
                else:
                    four[c, 0], four[c, 1] = q[chain_len - 1 - node, 0], q[chain_len - 1 - node, 1]
            if not quad_convex(four, min_sine):
                return 9
        at += size
    return 0


