"""Close one loop with strictly convex quads: the closure that should always exist.

When element extraction gets stuck on a loop the mesher must still finish, and it can: every
simple polygon with an even number of edges has a mesh of strictly convex quads with new nodes
inside only (Everett, Lenhart, Overmars, Shermer & Urrutia 1992). This module builds one.

Conventions of :mod:`freemesh.geom.planar` (float64 ``(..., 2)``, y-up, the loop CCW, first
point not repeated). ``quads`` index ``[loop; new_points]``, are CCW, pass ``convex_mask(..,
min_sine)`` and tile the loop; its edges are exactly the mesh's boundary edges (with no new
point: outside they belong to quads already made), interior edges are shared by two quads,
new points lie strictly inside; the result is deterministic. The algorithm is a recursive
decomposition (as Talbert & Parkinson's) with small-loop templates (as Paving's):

1. *Templates*: a convex 4-loop is its quad; a 6-loop the best diagonal split; 6-10 loops a
   *star* (one new point joined to every other vertex); a 6-loop with two straight vertices on
   a side a 1-to-3 *transition* (two new points). New points go where a vectorised pattern
   search finds the best worst quad. A good template ends the recursion.
2. Else a *split*: a *chord* inside the loop between two vertices, with ``k`` segments, ``k``
   of the parity that leaves both sides even, near length / size, and small enough that both
   sides weigh less than the loop (an edge weighs max(1, length / size): the recursion ends);
   or, at a corner under 60 degrees, a *corner cut*: the quad ``(i-1, i, i+1, x)``, ``x`` new
   beyond the corner's base (the only closure of a needle). Chords rank by the corners they
   leave (reflex and straight vertices split first, nothing sharp), the neck cut, balance and
   spacing; cuts by their quad and the corners left (shallow at ``x``: deep ones make notches).
   Sides are solved smaller first; a failure backtracks; loops known to fail are not retried.
3. A star-shaped loop no move closes gets a *ring*: spokes towards a kernel point g end on a
   convex inner loop W, closed in turn (a ring quad, fan triangle less fan triangle, is convex).
4. The search is heavy-tailed: it runs on a budget, and restarts with the ranks jittered
   (seeded; later also sharper chord parts allowed) when a search fails. New points are then
   smoothed (Laplacian, undone where it would lower the worst quad round a node or break
   convexity) and the mesh is checked in full.

Every quad is checked when made and the mesh at the end: a returned mesh is valid. That one is
always *found* is measured, not proven (tests, stress runs); failing, it raises RuntimeError.
A corner of sine at most ``min_sine`` is invalid input: no quad corner can fill it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from freemesh.geom import planar
from freemesh.geom.mesh import mesh_edges

TWO_PI = 2.0 * math.pi
#: Loops up to this many vertices try the templates before any split.
SMALL_LOOP = 10
#: A template whose worst quad reaches this element quality ends the recursion at once.
GOOD_TEMPLATE = 0.5
#: Moves tried at the top three levels of the recursion (two below) before a loop fails.
TRIES = 4
#: Searches: the first as ranked, the others with the ranks jittered, the last one longer.
RESTARTS = 12
#: Rank of a move that leaves a side only a ring can close, in a loop a template might close.
LAST_RESORT = -100.0


def quadrangulate_loop(
    loop: np.ndarray, size: float | None = None, min_sine: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """An all-quad mesh of the polygon ``loop`` with new points strictly inside only.

    ``size`` is the target edge length of new elements (default: the mean loop edge). Returns
    ``(new_points (m, 2), quads (q, 4) int64)``, quads indexing ``[loop; new_points]``. Raises
    ``ValueError`` for a loop that is not a simple CCW polygon with an even number ``n >= 4``
    of vertices, or that has a corner whose sine is at most ``min_sine``.
    """
    ring, origin = _checked_loop(loop, min_sine)
    n = len(ring)
    edge = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1)
    h = float(edge.mean() if size is None else size)
    if not (math.isfinite(h) and h > 0.0):
        raise ValueError(f"size must be a positive finite number, got {size!r}")
    cache: dict = {}  # pure geometry of loops met, shared by the restarts
    for attempt in range(RESTARTS):
        closer = _Closer(ring, h, min_sine, attempt, cache)
        if not closer.solve(np.arange(n), 0):
            continue
        quads = np.asarray(closer.quads, dtype=np.int64).reshape(-1, 4)
        xy = _smooth(closer.xy[: closer.count], quads, n, min_sine)
        if _is_valid(ring, xy[n:], quads, min_sine):
            return xy[n:] + origin, quads
    raise RuntimeError("quadrangulate_loop found no mesh (a defect: please report the loop)")


def _checked_loop(loop: np.ndarray, min_sine: float) -> tuple[np.ndarray, np.ndarray]:
    """The loop moved to its centroid (far away, cross products cancel), and the centroid."""
    ring = np.array(loop, dtype=np.float64)
    if ring.ndim != 2 or ring.shape[1] != 2:
        raise ValueError(f"loop must have shape (n, 2), got {ring.shape}")
    if len(ring) < 4 or len(ring) % 2:
        raise ValueError(f"loop needs an even number of at least 4 vertices, got {len(ring)}")
    if not np.isfinite(ring).all():
        raise ValueError("loop has non-finite coordinates")
    origin = ring.mean(axis=0)
    ring = ring - origin
    if not 0.0 <= min_sine < 1.0:
        raise ValueError(f"min_sine must lie in [0, 1), got {min_sine}")
    repeated = np.all(ring == np.roll(ring, -1, axis=0), axis=1).any()
    if repeated or planar.ring_self_crossings(ring):
        raise ValueError("loop is not a simple polygon")
    if planar.signed_area(ring) <= 0.0:
        raise ValueError("loop is clockwise (or has no area); it must be counter-clockwise")
    theta = planar.interior_angles(ring)
    sharp = (theta < 0.5 * math.pi) & (np.sin(theta) <= min_sine)
    if sharp.any():
        i = int(np.argmax(sharp))
        raise ValueError(
            f"corner {i} of the loop ({math.degrees(theta[i]):.3g} deg) is sharper than any "
            f"quad corner may be (its sine must exceed {min_sine})"
        )
    return ring, origin


class _Closer:
    """One search: a growing point array and the quads made so far.

    Points and quads are appended as the recursion goes deeper and cut back when it backtracks
    (it is depth first, so a mark taken before a move undoes exactly that move).
    """

    def __init__(self, ring: np.ndarray, h: float, ms: float, attempt: int, cache: dict) -> None:
        self.count = len(ring)
        self.xy = np.concatenate([ring, np.empty((max(64, 3 * self.count), 2))])
        self.quads: list[tuple[int, ...]] = []
        self.h, self.ms, self.cache = h, ms, cache
        self.amin = math.asin(min(ms * 1.05 + 1e-9, 1.0))  # the sharpest corner left
        self.scale = float(np.linalg.norm(np.ptp(ring, axis=0)))
        self.failed: set[bytes] = set()
        # Restarts jitter the ranks (seeded), then dare sharper chord parts; the last runs long.
        self.rng = np.random.default_rng(attempt) if attempt else None
        self.floor = math.radians(10.0 if attempt < RESTARTS // 2 else 4.0)
        area = planar.signed_area(ring) / h**2
        self.budget = (100 + 3 * (len(ring) + int(area))) * (10 if attempt == RESTARTS - 1 else 1)

    def commit(self, ids: np.ndarray, new_pts: np.ndarray, local: np.ndarray) -> np.ndarray:
        """Add points and the quads ``local`` over ``[ids; new points]``; returns the points'
        ids."""
        new_pts = np.asarray(new_pts, dtype=np.float64).reshape(-1, 2)
        while self.count + len(new_pts) > len(self.xy):
            self.xy = np.concatenate([self.xy, np.empty_like(self.xy)])
        table = np.concatenate([ids, np.arange(self.count, self.count + len(new_pts))])
        self.xy[table[len(ids) :]] = new_pts
        self.count += len(new_pts)
        self.quads.extend(tuple(int(v) for v in table[q]) for q in local)
        return table[len(ids) :]

    def mark(self) -> tuple[int, int]:
        return self.count, len(self.quads)

    def undo(self, mark: tuple[int, int]) -> None:
        self.count = mark[0]
        del self.quads[mark[1] :]

    def memo(self, kind: object, P: np.ndarray, make: Callable):
        """``make()`` for the loop ``P``: pure geometry, kept for later visits and restarts."""
        key = (kind, P.tobytes())
        return self.cache[key] if key in self.cache else self.cache.setdefault(key, make())

    def solve(self, ids: np.ndarray, depth: int) -> bool:
        """Mesh the loop ``ids``; on failure everything it added is taken back."""
        self.budget -= 1
        if self.budget < 0:  # out of work: what is closed stays, the rest fails fast
            return False
        P = self.xy[ids]
        key = np.roll(P, -int(np.lexsort(P.T[::-1])[0]), axis=0).tobytes()
        if key in self.failed:  # backtracking meets the same loops again and again
            return False
        mark = self.mark()
        if self.attempt(ids, P, depth):
            return True
        self.undo(mark)
        self.failed.add(key)
        return False

    def attempt(self, ids: np.ndarray, P: np.ndarray, depth: int) -> bool:
        m = len(ids)
        best = self.memo("t", P, lambda: _template(P, self.ms)) if m <= SMALL_LOOP else None
        if best is not None and (best[0] >= GOOD_TEMPLATE or m == 4):
            self.commit(ids, best[1], best[2])
            return True
        theta = planar.interior_angles(P)
        for score, move in self.moves(P, theta)[: TRIES if depth < 3 else 2] if depth < 200 else []:
            if best is not None and score < LAST_RESORT / 2:
                continue  # the template closes it better
            mark = self.mark()
            if all(self.solve(s, depth + 1) for s in sorted(self.apply(ids, move), key=len)):
                return True
            self.undo(mark)
        if best is not None:
            self.commit(ids, best[1], best[2])
            return True
        return self.ring(ids, P, depth)

    def apply(self, ids: np.ndarray, move: tuple) -> list[np.ndarray]:
        """Carry out a move; returns the loops it leaves to solve."""
        m = len(ids)
        if move[0] == "chord":
            _, i, j, k = move
            a, b = self.xy[ids[i]], self.xy[ids[j]]
            mid = self.commit(ids, a + np.arange(1, k)[:, None] / k * (b - a), [])
            return [
                np.concatenate([ids[i : j + 1], mid[::-1]]),
                np.concatenate([ids[j:], ids[: i + 1], mid]),
            ]
        _, i, x = move  # corner cut: the quad (i-1, i, i+1, x), then the loop through x
        (xi,) = self.commit(ids, x, np.array([[(i - 1) % m, i, (i + 1) % m, m]]))
        return [np.where(np.arange(m) == i, xi, ids)]

    def moves(self, P: np.ndarray, theta: np.ndarray) -> list[tuple]:
        """``(rank, move)`` of chords and cuts, best first, a cut at least every other place:
        the ranks do not compare well, and a loop chords do not close often needs a cut."""
        chords = list(self.memo(("c", self.floor), P, lambda: self.chords(P, theta)))
        cuts = list(self.memo("x", P, lambda: self.corner_cuts(P, theta)))
        if self.rng is not None:
            chords = [(s + self.rng.normal(), mv) for s, mv in chords]
            cuts = [(s + self.rng.normal(), mv) for s, mv in cuts]
        chords.sort(key=lambda sm: -sm[0])
        cuts.sort(key=lambda sm: -sm[0])
        out: list[tuple] = []
        while chords or cuts:
            take_cut = cuts and (not chords or cuts[0][0] >= chords[0][0] or len(out) % 2)
            out.append((cuts if take_cut else chords).pop(0))
        return out

    def chords(self, P: np.ndarray, theta: np.ndarray) -> list[tuple[float, tuple]]:
        """Ranked chords ``(score, ("chord", i, j, k))`` that lie inside the loop."""
        m = len(P)
        I, J = _pairs(P)
        nxt = np.roll(P, -1, axis=0)
        e, d = nxt - P, P[J] - P[I]
        elen, L = np.linalg.norm(e, axis=1), np.linalg.norm(d, axis=1)

        def ccw(u: np.ndarray, v: np.ndarray) -> np.ndarray:  # angle from u to v, [0, 2 pi)
            return np.mod(np.arctan2(planar.cross2(u, v), np.sum(u * v, axis=-1)), TWO_PI)

        phi_i, phi_j = ccw(e[I], d), ccw(e[J], -d)
        # The corners the chord leaves: at i on the side (i..j), at i on the other, same at j.
        parts = np.stack([phi_i, theta[I] - phi_i, theta[J] - phi_j, phi_j], axis=1)
        eA = J - I  # edges of the side (i..j)
        par = eA % 2
        # The spacing: the size pulled towards the edges at the ends (uneven loops are graded).
        hc = np.sqrt(self.h * 0.25 * (elen[I] + elen[I - 1] + elen[J] + elen[J - 1]))
        k = np.maximum(2 * np.round((L / hc - par) / 2) + par, 2 - par).astype(int)
        # Both sides lighter than the loop (an edge weighs max(1, length / size)): it ends.
        w = np.concatenate([[0.0], np.cumsum(np.maximum(1.0, elen / self.h))])
        cap = np.minimum(w[J] - w[I], w[-1] - w[J] + w[I]) - 0.5
        kmax = np.floor(cap).astype(int)
        k = np.minimum(k, kmax - (kmax - par) % 2)
        ok = np.all(parts > max(self.amin, self.floor), axis=1) & (k >= 2 - par)
        ok &= (L > 1e-9 * self.scale) & (L / self.h <= cap)
        I, J, L, parts, eA, hc, k = (v[ok] for v in (I, J, L, parts, eA, hc, k))
        if len(I) == 0:
            return []
        spacing = L / k
        cum = np.concatenate([[0.0], np.cumsum(planar.cross2(P, nxt))])
        area_a = 0.5 * (cum[J] - cum[I] + planar.cross2(P[J], P[I]))
        balance = np.clip(np.minimum(area_a, 0.5 * cum[-1] - area_a) / (0.5 * cum[-1]), 0, 0.5)
        arc = np.concatenate([[0.0], np.cumsum(elen)])
        arc_a = arc[J] - arc[I]
        neck = 1.0 - np.minimum(1.0, L / np.minimum(arc_a, arc[-1] - arc_a))
        # Worst corner left: sharp is bad, 75 degrees or more fine, one left reflex neither.
        cq = np.where(parts <= math.pi, np.clip(parts / math.radians(75.0), 0.0, 1.0), 0.8)
        refl = ((theta[I] > math.pi + 1e-6) & (parts[:, :2] <= math.pi).all(axis=1)).astype(float)
        refl += (theta[J] > math.pi + 1e-6) & (parts[:, 2:] <= math.pi).all(axis=1)
        flat = (np.abs(theta[I] - math.pi) <= 1e-6).astype(float)
        flat += np.abs(theta[J] - math.pi) <= 1e-6
        score = 3.0 * cq.min(axis=1) + 0.6 * refl + 0.3 * flat + 1.5 * neck + balance
        score += 0.7 * np.minimum(spacing / hc, hc / spacing)
        # A side of four vertices is best a good convex quad; a dart, or a triangle with points
        # on the chord, needs a ring, which cannot split a sharp corner.
        for side, quad in (
            (eA, np.stack([I, I + 1, I + 2, J], 1)),
            (m - eA, np.stack([J, J + 1, J + 2, I], 1) % m),
        ):
            four, tri = (side == 3) & (k == 1), (side == 2) & (k >= 2)
            good, q, _ = _assess(P[quad[four]], self.ms)
            sharp = [
                np.radians(planar.corner_angles(P[c])).min(axis=1, initial=7.0) < 3 * self.amin
                for c in (quad[four], quad[tri][:, [0, 1, 3]])
            ]
            bad = np.where(m <= SMALL_LOOP, LAST_RESORT, -2.5)
            score[four] += np.where(good, q, np.where(sharp[0], -np.inf, bad))
            score[tri] += np.where(sharp[1], -np.inf, bad - 0.5)
        order = np.argsort(-score, kind="stable")
        order = order[np.isfinite(score[order])]
        found: list[tuple[float, tuple]] = []
        eps = (1e-10 * self.scale) ** 2
        start, chunk = 0, 24
        while start < len(order) and len(found) < 2 * TRIES:  # visibility, best first
            sel = order[start : start + chunk]
            start, chunk = start + chunk, 4 * chunk
            a, b = P[I[sel]], P[J[sel]]
            t, ii, jj = np.arange(m)[None], I[sel][:, None], J[sel][:, None]
            hit = planar.segments_cross(a[:, None], b[:, None], P[None], nxt[None], eps)
            hit &= ~((t == ii) | (t == (ii - 1) % m) | (t == jj) | (t == jj - 1))
            dist = planar.point_segment_distance(P[None], a[:, None], b[:, None])
            clear = np.where((t == ii) | (t == jj), np.inf, dist).min(axis=1)
            vis = ~hit.any(axis=1) & (clear > 1e-9 * self.scale)
            room = np.minimum(1.0, clear / (0.5 * np.minimum(spacing[sel], hc[sel])))
            for q in np.nonzero(vis)[0][: 2 * TRIES]:
                c = sel[q]
                found.append((float(score[c] + room[q]), ("chord", *map(int, (I[c], J[c], k[c])))))
        return found

    def corner_cuts(self, P: np.ndarray, theta: np.ndarray) -> list[tuple[float, tuple]]:
        """Ranked cuts ``(score, ("cut", i, x))``: the quad ``(i-1, i, i+1, x)`` across a
        corner under 60 degrees with a new point ``x`` beyond its base."""
        m = len(P)
        # A cut leaves as many vertices: small loops would only go round, but for needles.
        top = math.radians(60.0 if m > 6 else 30.0 if m == 6 else -1.0)
        out: list[tuple[float, tuple]] = []
        nxt, idx = np.roll(P, -1, axis=0), np.arange(m)
        # x = c + al (a - c) + be (b - c), al, be > 0, al + be > 1: where the quad is convex
        # (al = be = 1: a parallelogram). Needles need x just beyond the base.
        g = np.array([0.508, 0.53, 0.56, 0.62, 0.7, 0.85, 1.0, 1.2])
        al, be = np.repeat(g, 8), np.tile(g, 8)
        al, be = al[al + be > 1.012, None], be[al + be > 1.012, None]
        for i in np.nonzero(theta < top)[0]:
            a, c, b = P[i - 1], P[i], P[(i + 1) % m]
            xs = c + al * (a - c) + be * (b - c)
            quads = np.stack([np.broadcast_to(p, xs.shape) for p in (a, c, b)] + [xs], axis=1)
            qa = np.radians(planar.corner_angles(quads))
            # The corners left at the ends: none sharper than the one cut (down to 20 degrees);
            # at x a reflex one, best shallow: deep ones make notches nothing closes later.
            left = np.stack([theta[i - 1] - qa[:, 0], theta[(i + 1) % m] - qa[:, 2]], axis=1)
            floor = max(self.amin, min(float(theta[i]), math.radians(20.0)))
            good, q, _ = _assess(quads, self.ms)
            good &= (left > floor).all(axis=1) & planar.points_in_ring(xs, P)
            rest = np.clip(left / math.radians(75.0), 0.0, 1.0).min(axis=1)
            shallow = np.clip((math.radians(310.0) - TWO_PI + qa[:, 3]) / math.radians(120.0), 0, 1)
            rank = np.minimum(q, rest) * shallow
            others = np.delete(P, [(i - 1) % m, i, (i + 1) % m], axis=0)
            taken: list[float] = []  # the best cut, and the best of another depth
            for t in np.argsort(-np.where(good, rank, -1.0), kind="stable")[: int(good.sum())]:
                x, quad, depth = xs[t], quads[t], float(al[t, 0] + be[t, 0])
                if len(taken) == 2 or (taken and abs(depth - taken[0]) < 0.3):
                    continue
                hit = planar.segments_cross(
                    np.stack([a, x])[:, None], np.stack([x, b])[:, None], P[None], nxt[None]
                )
                hit[0, (idx == (i - 1) % m) | (idx == (i - 2) % m)] = False
                hit[1, (idx == (i + 1) % m) | (idx == i)] = False
                gap = planar.point_segment_distance(others[:, None], quad[None], quad[_NEXT][None])
                blocked = hit.any() or planar.points_in_ring(others, quad).any()
                if blocked or gap.min(initial=np.inf) < 1e-9 * self.scale:
                    continue
                # Needles first: once chords have boxed one in, nothing closes it.
                bonus = 6.0 if theta[i] < math.radians(25.0) else 0.0
                out.append((1.0 + bonus + 3.0 * float(rank[t]) - len(taken), ("cut", int(i), x)))
                taken.append(depth)
        return out

    def ring(self, ids: np.ndarray, P: np.ndarray, depth: int) -> bool:
        """Close a star-shaped loop by a ring of quads round an inner loop, closed in turn."""
        m = len(P)
        j = np.arange(m)
        local = np.stack([j, (j + 1) % m, m + (j + 1) % m, m + j], axis=1)
        for W in self.memo("r", P, lambda: _ring_layers(P, self.ms)):
            mark = self.mark()
            if self.solve(self.commit(ids, W, local), depth + 1):
                return True
            self.undo(mark)
        return False


def _pairs(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Candidate chords ``i < j`` (not neighbours). All pairs for small loops; for large ones
    (all would cost O(m^3) to test) the near neighbours in space, which make the narrow cuts,
    and a few far along the loop, which make the balanced ones."""
    m = len(P)
    if m <= 64:
        I, J = np.triu_indices(m, 2)
    else:
        dist = np.linalg.norm(P[:, None] - P[None], axis=-1)
        near = np.argsort(dist, axis=1, kind="stable")[:, 1:17]
        offs = np.round(np.array([0.25, 1 / 3, 0.5]) * m).astype(int)
        far = (np.arange(m)[:, None] + np.concatenate([offs - 1, offs, offs + 1])[None]) % m
        J = np.concatenate([near, far], axis=1)
        I = np.broadcast_to(np.arange(m)[:, None], J.shape)
        I, J = np.unique(np.sort(np.stack([I.ravel(), J.ravel()], axis=1), axis=1), axis=0).T
    keep = (J - I >= 2) & (J - I <= m - 2)
    return I[keep], J[keep]


def _ring_layers(P: np.ndarray, ms: float) -> list[np.ndarray]:
    """Inner loops W for a ring round a star-shaped loop, best first (none if it is not).

    Seen from a point g of the kernel every vertex u is visible; w lies on the segment g-u, so
    the ring quad (u_i, u_i+1, w_i+1, w_i) is the triangle (g, u_i, u_i+1) less a triangle at
    g: convex. On a circle round g, W is strictly convex; nearer the homothetic copy of the loop
    it keeps the ring quads fuller, but may not be convex.
    """
    K = _kernel(P)
    if K is None:
        return []
    # g: of points in the kernel, the one whose spokes split every corner into the best sines
    c = K.mean(axis=0)
    cands = np.concatenate([[c], c + 0.5 * (K - c), c + 0.25 * (K - c)])
    nxt, prv = np.roll(P, -1, axis=0) - P, np.roll(P, 1, axis=0) - P
    s = cands[:, None] - P[None]
    ns = np.linalg.norm(s, axis=-1)
    sin1 = planar.cross2(nxt[None], s) / (np.linalg.norm(nxt, axis=1)[None] * ns)
    sin2 = planar.cross2(s, prv[None]) / (np.linalg.norm(prv, axis=1)[None] * ns)
    worst = np.minimum(sin1, sin2).min(axis=1)
    if worst.max() <= 0:
        return []
    g = cands[int(np.argmax(worst))]
    R = np.linalg.norm(P - g, axis=1)
    j = np.arange(len(P))
    local = np.stack([j, (j + 1) % len(P), len(P) + (j + 1) % len(P), len(P) + j], axis=1)
    out = []
    for lam in (0.6, 0.3, 0.0):
        W = g + (P - g) * (0.5 * ((1.0 - lam) * R.min() + lam * R) / R)[:, None]
        if (
            planar.convex_mask(W[None], ms)[0]
            and planar.convex_mask(np.concatenate([P, W])[local], ms).all()
        ):
            out.append(W)
    return out


def _template(P: np.ndarray, ms: float) -> tuple[float, np.ndarray, np.ndarray] | None:
    """The best closure of a small loop by a template, ``(worst quality, new points, local
    quads)``, or ``None``. Cheap families first; a good one ends the search."""
    m = len(P)
    if m == 4:
        ok, q, _ = _assess(P[None], ms)
        return (float(q[0]), np.zeros((0, 2)), np.arange(4)[None]) if ok[0] else None
    options: list[tuple[float, np.ndarray, np.ndarray]] = []
    if m == 6:  # the three diagonal splits
        local = (np.array([[0, 1, 2, 3], [3, 4, 5, 0]])[None] + np.arange(3)[:, None, None]) % 6
        ok, q, _ = _assess(P[local.reshape(-1, 4)], ms)
        for s in np.nonzero(ok.reshape(3, 2).all(axis=1))[0]:
            options.append((float(q.reshape(3, 2)[s].min()), np.zeros((0, 2)), local[s]))
    if max(options, key=lambda o: o[0], default=(0.0,))[0] >= GOOD_TEMPLATE:
        return max(options, key=lambda o: o[0])
    # A corner that is one quad's corner as it stands must be convex with room to spare.
    whole = planar.interior_angles(P) < math.pi - math.asin(ms) - 1e-3
    tops = [p for p in (0, 1) if whole[p + 1 :: 2].all()]
    if tops:  # stars: spokes from every other vertex to one new point, the others tips
        lo, hi = P.min(axis=0), P.max(axis=0)
        u = np.linspace(0.1, 0.9, 5)
        grid = lo + np.stack(np.meshgrid(u, u), axis=-1).reshape(-1, 2) * (hi - lo)
        r = np.arange(0, m, 2)[None] + np.array(tops)[:, None]
        local = np.stack([r, (r + 1) % m, (r + 2) % m, np.full_like(r, m)], axis=2)
        init = np.stack([np.concatenate([grid, [P.mean(0), P[x].mean(0)]]) for x in r])
        _add_options(options, P, local, init[:, :, None], ms)
    if m == 6 and max(options, key=lambda o: o[0], default=(0.0,))[0] < GOOD_TEMPLATE:
        # A strip on edge (v0, v1) (new points a = 6, b = 7) and three quads over it: the
        # 1-to-3 transition a 6-loop with two straight vertices on a side needs.
        v = (np.arange(6)[None] + np.arange(6)[:, None]) % 6
        v = v[whole[v[:, 2]] & whole[v[:, 5]]]
        table = np.concatenate([v, np.broadcast_to([6, 7], (len(v), 2))], axis=1)
        local = table[:, [[0, 1, 7, 6], [7, 1, 2, 3], [6, 7, 3, 4], [0, 6, 4, 5]]]
        mid = np.stack([P[v[:, [0, 4]]].mean(1), P[v[:, [1, 3]]].mean(1)], axis=1)
        far = np.stack([P[v[:, [0, 1, 4, 5]]].mean(1), P[v[:, [0, 1, 2, 3]]].mean(1)], axis=1)
        _add_options(options, P, local, np.stack([mid, far, (mid + far) / 2], axis=1), ms)
    return max(options, key=lambda o: o[0]) if options else None


def _add_options(options: list, P: np.ndarray, local: np.ndarray, init: np.ndarray, ms: float):
    """Place the new points of templates ``local`` ``(V, q, 4)`` (local index ``m + t`` is new
    point ``t``) to maximise each one's worst quad: the best of its starting sets ``init``
    ``(V, C, p, 2)``, then a shrinking pattern search moving one coordinate at a time, all
    variants at once. The valid ones join ``options``."""
    m, (V, _, p, _) = len(P), init.shape
    if V == 0:
        return

    def score(c: np.ndarray) -> np.ndarray:  # (V, T, p, 2) -> (V, T)
        T = c.shape[1]
        base = np.concatenate([np.broadcast_to(P, (V, T, m, 2)), c], axis=2)
        Q = base[
            np.arange(V)[:, None, None, None], np.arange(T)[None, :, None, None], local[:, None]
        ]
        ok, q, sine = (x.reshape(V, T, -1).min(axis=2) for x in _assess(Q.reshape(-1, 4, 2), ms))
        inside = planar.points_in_ring(c.reshape(-1, 2), P).reshape(V, T, p).all(axis=2)
        # Invalid placements score in [-2, -1] by their worst corner sine, so that the search
        # can climb out of them; points outside the loop score -3.
        return np.where(ok & inside, q, np.where(inside, -1.5 + 0.5 * sine, -3.0))

    s = score(init)
    c, q = init[np.arange(V), np.argmax(s, axis=1)], s.max(axis=1)
    moves = np.concatenate([np.eye(2 * p), -np.eye(2 * p)]).reshape(-1, p, 2)
    scale = float(np.ptp(P, axis=0).max())
    step = np.full(V, 0.1 * scale)
    for _ in range(8):  # smoothing polishes the points later: valid and decent will do
        if step.max() < 1e-2 * scale:
            break
        trial = c[:, None] + step[:, None, None, None] * moves[None]
        st = score(trial)
        t = np.argmax(st, axis=1)
        better = st[np.arange(V), t] > q
        c = np.where(better[:, None, None], trial[np.arange(V), t], c)
        q = np.where(better, st[np.arange(V), t], q)
        step = np.where(better, step, 0.4 * step)
    options.extend((float(q[v]), c[v], local[v]) for v in np.nonzero(q >= 0.0)[0])


_NEXT, _PREV = np.array([1, 2, 3, 0]), np.array([3, 0, 1, 2])


def _assess(Q: np.ndarray, ms: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For quads ``(N, 4, 2)``: ``convex_mask``, ``freemesh.geom.quality.element_quality`` and
    the worst corner sine, in one pass (the searches call this thousands of times)."""
    e = Q[:, _NEXT] - Q  # the edge out of each corner
    f = e[:, _PREV]  # the edge into it
    le = np.sqrt(np.sum(e * e, axis=2))
    lf = le[:, _PREV]
    cr = f[..., 0] * e[..., 1] - f[..., 1] * e[..., 0]
    ok = np.all(cr > ms * le * lf, axis=1)
    sine = np.min(cr / np.maximum(le * lf, 1e-300), axis=1)
    area = 0.5 * planar.cross2(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1])
    root = np.sqrt(np.maximum(area, 0.0))[:, None]
    ratio = np.minimum(le, root) / np.maximum(np.maximum(le, root), 1e-300)
    ang = np.degrees(np.mod(np.arctan2(cr, -np.sum(e * f, axis=2)), TWO_PI))
    qa = np.prod(np.maximum(1.0 - np.abs(ang - 90.0) / 90.0, 0.0), axis=1)
    q = np.where(area > 0.0, np.sqrt(np.prod(ratio, axis=1) ** 0.25 * qa**0.25), 0.0)
    return ok, q, sine


def _kernel(P: np.ndarray) -> np.ndarray | None:
    """The kernel of a polygon (the points that see all of it), as a convex polygon clipped
    half-plane by half-plane; ``None`` when it is empty."""
    lo, hi = P.min(axis=0), P.max(axis=0)
    K = np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
    for a, b in zip(P, np.roll(P, -1, axis=0), strict=True):
        inside = planar.cross2(b - a, K - a)
        after = np.roll(inside, -1)
        cut = (inside > 0) != (after > 0)
        w = inside / np.where(cut, inside - after, 1.0)  # where edge t of K meets the line
        meet = K + w[:, None] * (np.roll(K, -1, axis=0) - K)
        K = np.stack([K, meet], axis=1)[np.stack([inside > 0, cut], axis=1)]
        if len(K) < 3:
            return None
    return K if planar.polygon_areas(K[None])[0] > 0 else None


def _smooth(xy: np.ndarray, quads: np.ndarray, n_fixed: int, ms: float) -> np.ndarray:
    """Laplacian smoothing of the new points, undone at a node where it would lower the worst
    quad round it, and at the nodes of any quad it would make fail ``convex_mask``."""
    x, N = xy.copy(), len(xy)
    edges, _ = mesh_edges(quads)
    a, b = edges[:, 0], edges[:, 1]
    deg = np.maximum(np.bincount(edges.ravel(), minlength=N), 1)[:, None]
    free = (np.arange(N) >= n_fixed)[:, None]
    order = np.argsort(quads.ravel(), kind="stable")
    used, starts = np.unique(quads.ravel()[order], return_index=True)

    def worst(y: np.ndarray) -> np.ndarray:  # the worst quad round each node, -1 if invalid
        ok, q, _ = _assess(y[quads], ms)
        return np.minimum.reduceat(np.where(ok, q, -1.0)[order // 4], starts)

    q_old = worst(x)
    for _ in range(20):
        nb = [np.bincount(a, x[b, c], N) + np.bincount(b, x[a, c], N) for c in (0, 1)]
        trial = np.where(free, x + 0.7 * (np.stack(nb, axis=1) / deg - x), x)
        back = used[worst(trial) < q_old]
        trial[back] = x[back]
        for _ in range(20):  # putting nodes back may spoil a neighbour's quad: again
            ok = _assess(trial[quads], ms)[0]
            if ok.all():
                break
            back = np.unique(quads[~ok])
            trial[back] = x[back]
        else:
            break
        if np.array_equal(trial, x):
            break
        x, q_old = trial, worst(trial)
    return x


def _is_valid(ring: np.ndarray, new: np.ndarray, quads: np.ndarray, ms: float) -> bool:
    """Every property promised: convex CCW quads, the loop's edges exactly the boundary edges
    (each directed edge used once, interior ones both ways), the area, the angle sums round
    every node, new points strictly inside."""
    n, xy = len(ring), np.concatenate([ring, new])
    N = len(xy)
    if len(quads) == 0 or quads.min() < 0 or quads.max() >= N or len(np.unique(quads)) != N:
        return False
    corners, after = xy[quads], np.roll(quads, -1, axis=1)
    key = quads * N + after
    loose = np.sort(key[~np.isin(after * N + quads, key)])
    angles = np.bincount(quads.ravel(), np.radians(planar.corner_angles(corners)).ravel(), N)
    area = planar.signed_area(ring)
    gap = planar.point_segment_distance(new[:, None], ring[None], np.roll(ring, -1, 0)[None])
    return bool(
        planar.convex_mask(corners, ms).all()
        and len(np.unique(key)) == key.size
        and np.array_equal(loose, np.arange(n) * N + (np.arange(n) + 1) % n)
        and abs(planar.polygon_areas(corners).sum() - area) <= 1e-9 * area
        and np.allclose(angles, np.r_[planar.interior_angles(ring), [TWO_PI] * (N - n)], atol=1e-6)
        and planar.points_in_ring(new, ring).all()
        and gap.min(initial=np.inf) > 1e-12 * float(np.linalg.norm(np.ptp(ring, axis=0)))
    )
