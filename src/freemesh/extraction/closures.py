"""Closures: how the mesher finishes loops that ordinary steps leave behind.

* a loop of four vertices is one quad (:func:`four_loop_closure`, shared with the RL
  environment's automatic closure) and a loop of six the better of its two-quad splits
  (:func:`small_loop_closure`);
* a small stuck loop is filled by a star of quads round one new point (:func:`star_closure`) or
  by a bounded depth-first search over its cuts (:func:`solve_small_loop`);
* any stuck loop that is a simple polygon closes by quadrangulation
  (:func:`quadrangulate_into_front`);
* the quads around the smallest loop are given back to it so that a larger region is meshed
  again (:func:`absorb_around_smallest_loop`).

Loops, vertices and quads follow :mod:`freemesh.extraction.front` (CCW loops, the region on
the left).
"""

from __future__ import annotations

import math

import numpy as np

from freemesh.extraction import rules
from freemesh.extraction.front import Front, Loop, Vertex
from freemesh.extraction.rules import Candidate, Rule, Tolerances
from freemesh.geom import planar
from freemesh.geom.quality import element_quality, quad_quality


def four_loop_closure(front: Front, k: int, tol: Tolerances) -> Candidate | None:
    """The quad a four-vertex loop ``k`` forms, if it is a valid element."""
    cand = rules.propose(front, (k, 1), Rule.CLOSE_RIGHT, None, tol)
    return cand if rules.check(front, cand, tol).ok else None


def small_loop_closure(front: Front, tol: Tolerances, banned) -> Candidate | None:
    """A loop of 4 vertices closes by its quad; one of 6 by the better two-quad split.

    A loop that does not close is remembered as such (loops are immutable), so a small loop
    left open costs its test once, not at every step."""
    if len(front.loops) <= 8:
        small = [k for k, lp in enumerate(front.loops) if len(lp.ids) in (4, 6)]
    else:  # many loops (a large domain): their lengths without walking them in Python
        lengths = np.diff(front.joined()[2])
        small = np.flatnonzero((lengths == 4) | (lengths == 6)).tolist()
    for k in small:
        lp = front.loops[k]
        n = len(lp)
        if not banned and (lp.no_closure is tol or lp.no_closure == tol):
            continue
        if n == 4:
            cand = four_loop_closure(front, k, tol)
            if cand is not None and rules.choice_key(front, cand) not in banned:
                return cand
        else:
            best, best_q = None, -math.inf
            for i in range(3):  # splits along the diagonals (i-1, i+2)
                cand = rules.propose(front, (k, i), Rule.CLOSE_RIGHT, None, tol)
                if not rules.check(front, cand, tol).ok or rules.choice_key(front, cand) in banned:
                    continue
                rest = np.array([lp.pts[(i + 2 + j) % 6] for j in range(4)])
                q = min(quad_quality(cand.quad), float(element_quality(rest[None])[0]))
                if q > best_q and planar.quad_convex(rest, tol.min_corner_sine):
                    best, best_q = cand, q
            if best is not None:
                return best
        if not banned:
            lp.no_closure = tol
    return None


def absorb_around_smallest_loop(front: Front, keys: list) -> int:
    """Give the quads along the smallest loop back to it; returns the grown loop's size (0: none).

    A stuck loop is usually a left-over whose neighbours were cut without room for it; taking
    them back makes a larger region with more ways to fill it. Only quads that share an edge
    with the loop and can be absorbed cleanly (see :meth:`Front.absorb`) are taken.
    """
    k = min(range(len(front.loops)), key=lambda k: (len(front.loops[k]), k))
    return absorb_around_loop(front, keys, k)


def grown_loop(front: Front, members: set[int]) -> int:
    """The loop holding most of the nodes ``members`` (where a loop went when it grew)."""
    return max(range(len(front.loops)), key=lambda j: len(members.intersection(front.loops[j].ids)))


def absorb_around_loop(front: Front, keys: list, k: int) -> int:
    """Give the quads along loop ``k`` back to it (as :func:`absorb_around_smallest_loop`);
    returns the grown loop's size (0: none)."""
    ids = front.loops[k].ids.tolist()
    members = set(ids)
    n = len(ids)
    edge_owner = {}
    for e, quad in enumerate(front.elements):
        if members.intersection(quad):
            for j in range(4):
                edge_owner[(quad[j], quad[(j + 1) % 4])] = e
    around = sorted(
        {
            edge_owner[(ids[(i + 1) % n], ids[i])]
            for i in range(n)
            if (ids[(i + 1) % n], ids[i]) in edge_owner
        },
        reverse=True,
    )
    taken = 0
    for e in around:  # highest index first: absorbing does not move lower ones
        if front.absorb(e):
            del keys[e]
            taken += 1
    if not taken:
        return 0
    return max(len(lp) for lp in front.loops if members & set(lp.ids.tolist()))


#: A star whose worst quad is below this element quality (eq. 14-16) is not cut: the
#: absorbs and the quadrangulation that follow close such a loop better (D6: a star's sliver
#: of scaled Jacobian 0.05 where the absorb's remeshing gave 0.34).
STAR_MIN_QUALITY = 0.3


def star_closure(front: Front, tol: Tolerances, keys: list) -> bool:
    """Fill a small stuck loop with a star of quads round one new interior point.

    For a loop of ``n`` (even, at most 12) vertices, the quads ``(v_2i, v_2i+1, v_2i+2, c)``
    around a centre ``c`` tile it when every one is strictly convex and counter-clockwise and
    their areas add up to the loop's. Both alternations and a grid of centres inside the loop
    are tried; the tiling with the best worst quad is cut directly (it is checked here, as a
    whole, rather than quad by quad against the front).
    """
    for k in sorted(range(len(front.loops)), key=lambda k: len(front.loops[k])):
        lp = front.loops[k]
        n = len(lp)
        if n > 12 or n % 2:
            continue
        pts = lp.pts
        area = lp.area
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        g = np.linspace(0.1, 0.9, 9)
        grid = lo + (hi - lo) * np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
        centres = np.vstack([pts.mean(axis=0), grid])
        best, best_q = None, STAR_MIN_QUALITY
        m, half = len(centres), n // 2
        for offset in (0, 1):
            idx = [(offset + 2 * t + j) % n for t in range(half) for j in range(3)]
            tri = np.broadcast_to(pts[idx].reshape(1, half, 3, 2), (m, half, 3, 2))
            # Every centre at once: (centres, quads of the star, corners, xy).
            quads = np.concatenate(
                [tri, np.broadcast_to(centres[:, None, None, :], (m, half, 1, 2))], axis=2
            )
            d02, d13 = quads[..., 0, :] - quads[..., 2, :], quads[..., 1, :] - quads[..., 3, :]
            areas = 0.5 * planar.cross2(d02, d13)
            ok = np.all(areas > 0, axis=1) & (np.abs(areas.sum(axis=1) - area) <= 1e-9 * abs(area))
            ok &= planar.convex_mask(quads, tol.min_corner_sine).all(axis=1)
            if not ok.any():
                continue
            worst = np.full(m, -np.inf)
            worst[ok] = element_quality(quads[ok].reshape(-1, 4, 2)).reshape(-1, half).min(axis=1)
            j = int(np.argmax(worst))  # the first of the best, as the loop over centres gave
            if worst[j] > best_q:
                best, best_q = (offset, centres[j]), float(worst[j])
        if best is None:
            continue
        offset, c = best
        # Cut the star quad by quad: rule 0 at each v_2i+1 onto the centre (new, then shared).
        ids = [int(i) for i in lp.ids]
        centre: int | np.ndarray = c
        for t in range(n // 2):
            a, b, cc = (ids[(offset + 2 * t + j) % n] for j in range(3))
            pos = int(np.flatnonzero(front.loops[k].ids == b)[0])
            front.cut((k, pos), 1, 1, [centre])
            keys.append(("star", a, b, cc))
            if t == 0:
                centre = front.n_nodes - 1
        return True
    return False


def solve_small_loop(front: Front, tol: Tolerances, keys: list, budget: int, stats) -> bool:
    """Close the smallest stuck loop (at most 10 vertices) by a bounded depth-first search.

    At every level the search tries, at each vertex of the loop, the closing rules, connections
    to every other vertex and edge of the loop, and new points on a grid inside it, in order of
    eq. 18; it undoes dead ends and stops at the first complete tiling or when ``budget``
    validity checks are spent (leaving the front as it was).
    """
    small = [k for k in range(len(front.loops)) if len(front.loops[k]) <= 10]
    if not small:
        return False
    k = min(small, key=lambda k: len(front.loops[k]))
    target_ids = set(front.loops[k].ids.tolist())
    spent = [0]
    made: list = []

    def loop_index() -> int | None:
        # The loops descending from the stuck one share its vertices.
        for j, lp in enumerate(front.loops):
            if target_ids & set(lp.ids.tolist()):
                return j
        return None

    def dfs(depth: int) -> bool:
        j = loop_index()
        if j is None:
            return True  # the stuck loop is filled
        if depth > 8 or spent[0] > budget:
            return False
        lp = front.loops[j]
        options = []
        for i in range(len(lp)):
            for cand in _loop_candidates(front, (j, i), tol):
                spent[0] += 1
                stats.checks += 1
                if rules.check(front, cand, tol).ok:
                    options.append((-rules.reward_of(front, cand), len(options), cand))
        options.sort(key=lambda t: (t[0], t[1]))
        for _, _, cand in options[:6]:
            made.append(cand)
            rules.apply(front, cand)
            target_ids.update(int(x) for x in front.elements[-1])
            if dfs(depth + 1):
                return True
            front.undo()
            made.pop()
        return False

    if dfs(0):
        keys.extend(made)
        return True
    return False


def _loop_candidates(front: Front, v: Vertex, tol: Tolerances):
    k, i = v
    lp = front.loops[k]
    n = len(lp)
    yield rules.propose(front, v, Rule.CLOSE_RIGHT, None, tol)
    yield rules.propose(front, v, Rule.CLOSE_LEFT, None, tol)
    for j in range(n):
        if (j - i) % n in (0, 1, n - 1):
            continue
        yield rules.propose(front, v, Rule.ADD_VERTEX, lp.pts[j], tol)
        yield rules.propose(front, v, Rule.ADD_TWO, lp.pts[j], tol, second=lp.pts[(j + 1) % n])
    lo, hi = lp.pts.min(axis=0), lp.pts.max(axis=0)
    g = np.linspace(0.15, 0.85, 6)
    grid = lo + (hi - lo) * np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    for p in grid[planar.points_in_ring(grid, lp.pts)]:  # one test for the whole grid
        yield rules.propose(front, v, Rule.ADD_VERTEX, p, tol)


def quadrangulate_into_front(front: Front, k: int, tol: Tolerances) -> int:
    """Close loop ``k`` whatever its shape with :func:`freemesh.extraction.quadrangulate.
    quadrangulate_loop` (chord splits and templates; new points inside only); returns the
    number of quads made, 0 when it cannot (a corner too sharp for a quad). A loop that walks a
    cut line twice (a hole not yet reached) is first split by a chord from the outside part to
    the hole (:func:`split_at_slit`), and each part closed. Undo history is cleared."""
    from freemesh.extraction.quadrangulate import quadrangulate_loop

    lp = front.loops[k]
    if len(np.unique(lp.ids)) != len(lp):
        if not split_at_slit(front, k, tol):
            return 0
        # The parts take the loop's place, k and k + 1; close the later one first.
        return quadrangulate_into_front(front, k + 1, tol) + quadrangulate_into_front(front, k, tol)
    try:
        new_points, quads = quadrangulate_loop(lp.pts, min_sine=tol.min_corner_sine)
    except (ValueError, RuntimeError):  # a corner too sharp, or no mesh found
        return 0
    ids = np.concatenate([lp.ids, [front.add_node(p) for p in new_points]]).astype(np.int64)
    front.add_elements([tuple(int(x) for x in ids[q]) for q in quads])
    del front.loops[k]
    front.history.clear()
    return len(quads)


def split_at_slit(front: Front, k: int, tol: Tolerances) -> bool:
    """Split loop ``k``, which walks a cut line to a hole and back, by a chord from a vertex
    outside the cut line's innermost node ``h`` to a vertex of the hole: each part holds every
    node of that cut line once. The chord gets ``c`` segments, ``c`` of the parity that leaves
    both parts even, near its length over the local size. The shortest admissible chord is
    taken: inside the corners at both ends, crossing no edge, clear of other vertices."""
    lp = front.loops[k]
    ids, pts, n = lp.ids, lp.pts, len(lp)
    _, inverse, counts = np.unique(ids, return_inverse=True, return_counts=True)
    once = counts[inverse] == 1
    repeated = np.flatnonzero(~once)
    # The innermost repeated node: its two visits are the closest along the loop.
    best = None
    for p1 in repeated:
        others = np.flatnonzero(ids == ids[p1])
        for p2 in others[others > p1]:
            if best is None or p2 - p1 < best[1] - best[0]:
                best = (int(p1), int(p2))
    if best is None:
        return False
    p1, p2 = best
    inner = np.arange(p1 + 1, p2)
    outer = np.concatenate([np.arange(p2 + 1, n), np.arange(0, p1)])
    inner, outer = inner[once[inner]], outer[once[outer]]
    if not len(inner) or not len(outer):
        return False
    a0, b0 = pts, np.roll(pts, -1, axis=0)
    angles = lp.angles
    size = float(np.linalg.norm(b0 - a0, axis=1).mean())
    d = np.linalg.norm(pts[outer][:, None] - pts[inner][None], axis=2)
    for flat in np.argsort(d, axis=None, kind="stable")[:400]:
        ia, ib = divmod(int(flat), len(inner))
        pa, pb = int(outer[ia]), int(inner[ib])
        a, b = pts[pa], pts[pb]
        if not (_inside_corner(pts, angles, pa, b - a) and _inside_corner(pts, angles, pb, a - b)):
            continue
        edge = np.arange(n)
        near = (edge != pa) & (edge != (pa - 1) % n) & (edge != pb) & (edge != (pb - 1) % n)
        if planar.segments_cross(a, b, a0[near], b0[near]).any():
            continue
        rest = np.ones(n, dtype=bool)
        rest[[pa, pb]] = False
        if planar.point_segment_distance(pts[rest], a, b).min() < 0.2 * size:
            continue
        c = max(1, round(float(d[ia, ib]) / size))
        if (c - (pb - pa)) % 2:  # both parts even: c and the positions between a and b agree
            c += 1
        chord = [front.add_node(a + (b - a) * (j / c)) for j in range(1, c)]
        first = np.concatenate([ids[np.arange(pa, pa + (pb - pa) % n + 1) % n], chord[::-1]])
        second = np.concatenate([ids[np.arange(pb, pb + (pa - pb) % n + 1) % n], chord])
        front.loops[k : k + 1] = [Loop(first, front._nodes), Loop(second, front._nodes)]
        front.history.clear()
        return True
    return False


def _inside_corner(pts: np.ndarray, angles: np.ndarray, i: int, direction: np.ndarray) -> bool:
    """Whether ``direction`` leaves vertex ``i`` strictly inside its corner (15 degrees apart
    from either edge)."""
    n = len(pts)
    e = pts[(i + 1) % n] - pts[i]
    phi = math.atan2(e[0] * direction[1] - e[1] * direction[0], float(e @ direction))
    phi = phi + 2 * math.pi if phi < 0 else phi
    margin = math.radians(15.0)
    return margin < phi < angles[i] - margin
