"""The mesher's ordinary steps in compiled code: many steps per call, not one.

:func:`run` makes the steps of :func:`freemesh.extraction.mesher.extract_all` that need no
Python — the reference vertices by angle (dead ends passed over), at each the state ``S_t``,
the policy's forward pass and rule order, every candidate proposed, tested and scored
(:func:`freemesh.extraction.candidate_kernels.vertex_candidates`), the winner cut off the front,
the dead ends marked and revived, loops of four and six vertices closed, the search with the
tolerances relaxed — until something rare needs the Python loop: a step that finds nothing
even so (star closures, absorbs, quadrangulation, backtracking), a banned choice, the work
bound spent or the progress bar due. It returns why (:data:`DONE` .. :data:`FAILED`); the
decisions and the floats are those of the Python step (``vertex_search``, ``Front.cut``,
``DeadEnds``), so a mesh is the same whichever loop made it.

The state is one :class:`StepState` (a numba StructRef): the front as typed lists of loop
arrays (ids, points, angles; the Python loop each came from, ``-1`` for a new one; whether it is
known not to close), the node array with its capacity, the cuts made (their elements and
candidates), the last :data:`HISTORY` old loops for undo, the dead ends and the settings.
:mod:`freemesh.extraction.step_loop` loads it from a ``Front`` and writes the result back.
"""

from __future__ import annotations

import math

import numpy as np

from freemesh.extraction.candidate_kernels import _propose, _test, vertex_candidates
from freemesh.extraction.kernels import ALL, corner_angle, mlp_forward, observe, spliced_angles
from freemesh.extraction.step_state import (
    BUDGET,
    CHECKS,
    FALLBACKS,
    FIRST,
    FLOOR,
    FRONT_W,
    HAS_BAR,
    HAS_SIZES,
    HISTORY,
    MAX_STEPS,
    N_CUTS,
    N_DEAD,
    N_ELEMENTS,
    N_NEW,
    N_NODES,
    PULL,
    R0,
    RELAXED,
    SEARCH,
    SIZE_W,
    STEPS,
    VALENCE_W,
    VPS,
)
from freemesh.geom.compiled import kernel
from freemesh.geom.planar import quad_convex
from freemesh.geom.quality import quad_quality
from freemesh.geom.sizefield import grid_value

#: Why :func:`run` returned: the front is empty; the progress bar is due; the work bound is
#: spent; a choice is banned at this level; the step found nothing, with the tolerances
#: relaxed too.
DONE, BAR, WORK, BANNED, FAILED = range(5)
#: Radius of the fan sectors (:data:`freemesh.extraction.state.FAN_RADIUS`).
FAN_RADIUS = 3.0
#: Margin on a dead end's reach (:data:`freemesh.extraction.dead_ends.REACH_MARGIN`).
REACH_MARGIN = 1.25
_CHAIN = np.array([[1, 1], [1, 2], [2, 1], [0, 1]], dtype=np.int64)


# ---------------------------------------------------------------------------------- the loop


@kernel
def run(st, step_first: bool) -> int:
    """Steps until the front is empty or Python is needed; why it stopped (:data:`DONE` ..).
    ``step_first``: Python has begun the first step (counted it, found no small loop to
    close), the search is left."""
    while len(st.ids) > 0:
        if not step_first:
            why = _blocked(st)
            if why != DONE:
                return why
            st.cnt[STEPS] += 1
            j, i, c = _small_loop(st)
            if j >= 0:
                _apply(st, c, j, i)
                continue
        step_first = False
        c, k, i = _step(st)
        if c < 0:
            st.cnt[RELAXED] += 1
            none = np.empty(0, dtype=np.int64)
            c, k, i = _search(st, 0, none, none, True)  # the tolerances relaxed, no dead ends
            if c < 0:
                return FAILED
        _apply(st, c, k, i)
    return DONE


@kernel
def _small_loop(st):
    """``closures.small_loop_closure`` with no bans: the first loop of four or six vertices
    that closes — by its quad, or by the better of its two-quad splits — as ``(loop,
    position, scratch row)`` of the quad to cut (rule 1 there), ``(-1, -1, -1)`` if none does;
    the loops that do not close are remembered (``noclose``)."""
    for j in range(len(st.ids)):
        n = len(st.ids[j])
        if (n != 4 and n != 6) or st.noclose[j]:
            continue
        if n == 4:
            if _closes(st, j, 1, 0):
                return j, 1, 0
        else:
            best, best_q = -1, -np.inf
            rest = np.empty((4, 2))
            for i in range(3):  # splits along the diagonals (i - 1, i + 2)
                if not _closes(st, j, i, i):
                    continue
                for t in range(4):
                    rest[t] = st.pts[j][(i + 2 + t) % 6]
                q = min(quad_quality(st.quads[i]), _element_quality(rest))
                if q > best_q and quad_convex(rest, st.tol[0]):
                    best, best_q = i, q
            if best >= 0:
                return j, best, best
        st.noclose[j] = True
    return -1, -1, -1


@kernel
def _closes(st, j: int, i: int, c: int) -> bool:
    """Whether rule 1 at vertex ``i`` of loop ``j`` is valid (``closures.four_loop_closure``'s
    test); its quad in scratch row ``c``."""
    pts, ids = st.pts[j], st.ids[j]
    corner_ids = np.empty(4, dtype=np.int64)
    corner_pos = np.empty(4, dtype=np.int64)
    rem = np.empty(8)
    quad, row = st.quads[c], st.info[c]
    size = _propose(
        pts, ids, i, 1, 0.0, 0.0, 0.0, 0.0, False, st.tol[5], quad, corner_ids, corner_pos, ALL
    )
    row[0], row[1], row[2] = 1, -1, -1
    row[3] = _test(st.nodes, pts, ids, st.angles[j], i, row, quad, size, st.tol, rem, ALL)
    return row[3] == 0


@kernel
def _element_quality(q: np.ndarray) -> float:
    """:func:`freemesh.geom.quality.element_quality` of one quad, its numpy operations in their
    order, so the same float (``tests/test_step_loop.py``); the closures of six-vertex loops
    compare it."""
    lengths = np.empty(4)
    terms = np.empty(4)
    for j in range(4):
        k = (j + 1) % 4
        dx, dy = q[k, 0] - q[j, 0], q[k, 1] - q[j, 1]
        lengths[j] = np.sqrt(dx * dx + dy * dy)
        terms[j] = q[j, 0] * q[k, 1] - q[k, 0] * q[j, 1]
    area = 0.5 * (((terms[0] + terms[1]) + terms[2]) + terms[3])
    if not area > 0.0:
        return 0.0
    root = np.sqrt(area)
    edge, angle = 1.0, 1.0
    for j in range(4):
        hi = max(lengths[j], root)
        ratio = min(lengths[j], root) / hi if hi > 0.0 else 0.0
        edge *= ratio if np.isfinite(ratio) else 0.0
        k, h = (j + 1) % 4, (j + 3) % 4
        nx, ny = q[k, 0] - q[j, 0], q[k, 1] - q[j, 1]
        px, py = q[h, 0] - q[j, 0], q[h, 1] - q[j, 1]
        ang = np.arctan2(nx * py - ny * px, nx * px + ny * py)
        if ang < 0.0:
            ang += 2.0 * np.pi
        angle *= max(1.0 - abs(ang * (180.0 / np.pi) - 90.0) / 90.0, 0.0)
    return np.sqrt(edge**0.25 * angle**0.25)


@kernel
def _blocked(st) -> int:
    """What the Python loop must do before the next step (:data:`DONE`: nothing)."""
    cnt, ip = st.cnt, st.ip
    steps = cnt[STEPS] + 1
    if ip[HAS_BAR] != 0 and steps % 512 == 0:
        return BAR
    if cnt[CHECKS] > ip[BUDGET] or steps > ip[MAX_STEPS]:
        return WORK
    level = ip[N_ELEMENTS] + cnt[N_NEW]
    for b in st.bans:
        if b == level:
            return BANNED
    return DONE


@kernel
def _step(st):
    """``mesher._step`` for ``choose: best`` with no bans: the first ``vertices_per_step``
    vertices by angle with the quality floor, then the search with none. ``(candidate,
    loop, position)``, candidate -1 if none."""
    cnt, ip = st.cnt, st.ip
    tried_k, tried_i = _lowest(st, ip[VPS], 1 if cnt[N_DEAD] > 0 else 0)
    for t in range(len(tried_k)):
        c = _at_vertex(st, tried_k[t], tried_i[t], st.fp[FLOOR], False, False)
        if c >= 0:
            cnt[FIRST if c == 0 else FALLBACKS] += 1
            return c, tried_k[t], tried_i[t]
    cnt[FALLBACKS] += 1
    return _search(st, 2 if cnt[N_DEAD] > 0 else 0, tried_k, tried_i, False)


@kernel
def _search(st, skip: int, tried_k: np.ndarray, tried_i: np.ndarray, relaxed: bool):
    """``mesher._search`` with no floor: up to ``search_vertices`` vertices by angle other
    than the ``tried`` ones (those flagged dead passed over as ``_lowest``'s ``skip`` says),
    with the relaxed tolerances if ``relaxed`` (no dead ends then)."""
    cnt, ip = st.cnt, st.ip
    ks, is_ = _lowest(st, ip[SEARCH] + len(tried_k), skip)
    count = 0
    for t in range(len(ks)):
        seen = False
        for u in range(len(tried_k)):
            if tried_k[u] == ks[t] and tried_i[u] == is_[t]:
                seen = True
        if seen:
            continue
        if cnt[CHECKS] > ip[BUDGET] or count >= ip[SEARCH]:
            return -1, -1, -1
        count += 1
        c = _at_vertex(st, ks[t], is_[t], 0.0, True, relaxed)
        if c >= 0:
            return c, ks[t], is_[t]
    return -1, -1, -1


@kernel
def _lowest(st, n: int, skip: int):
    """``Front.lowest_vertices``: the ``n`` vertices of least angle (ties to the lower loop,
    then position), those at nodes flagged dead passed over (``skip`` 1: the floor's flags,
    2: the full search's, 0: none)."""
    flags = st.floor if skip == 1 else st.full
    best = np.full(max(n, 1), np.inf)
    at_k = np.full(max(n, 1), -1)
    at_i = np.full(max(n, 1), -1)
    if n <= 0:
        return at_k[:0], at_i[:0]
    for k in range(len(st.ids)):
        ids, angles = st.ids[k], st.angles[k]
        for i in range(len(ids)):
            v = angles[i]
            if not np.isfinite(v) or (at_k[n - 1] >= 0 and v >= best[n - 1]):
                continue
            if skip != 0 and ids[i] < len(flags) and flags[ids[i]]:
                continue
            s = n - 1
            while s > 0 and (at_k[s - 1] < 0 or best[s - 1] > v):
                best[s], at_k[s], at_i[s] = best[s - 1], at_k[s - 1], at_i[s - 1]
                s -= 1
            best[s], at_k[s], at_i[s] = v, k, i
    count = 0
    while count < n and at_k[count] >= 0:
        count += 1
    return at_k[:count], at_i[:count]


# ---------------------------------------------------------------------------------- a vertex


@kernel
def policy_order(st, state: np.ndarray):
    """The policy's rule order and local point for one state (``MLPPolicy.rule_order``)."""
    out = mlp_forward((state - st.mean) / st.std, st.params, st.sizes)
    n_rules = st.head[1]
    if st.head[0] == 0:  # classify: rule logits, then the point
        order = np.argsort(-out[:n_rules], kind="mergesort")
        return order.astype(np.int64), out[n_rules : n_rules + 2].copy()
    order = np.argsort(np.abs(np.arange(n_rules) - out[0]), kind="mergesort")
    return order.astype(np.int64), out[1:3].copy()


@kernel
def _at_vertex(st, k: int, i: int, floor: float, wide: bool, relaxed: bool) -> int:
    """``vertex_search.at_vertex`` with ``choose: best`` and no bans: the winning candidate's
    row in the scratch (-1 if none, and the vertex marked dead unless ``relaxed``: then the
    relaxed tolerances are used and there are no dead ends)."""
    pts, ids, angles = st.pts[k], st.ids[k], st.angles[k]
    out = observe(pts, i, angles[i], FAN_RADIUS)
    scale = out[20]
    target = scale
    if st.fp[HAS_SIZES] != 0.0:
        gp = st.gridp
        target = grid_value(st.grid, gp[0], gp[1], gp[2], out[16], out[17])
        if st.fp[PULL] != 0.0:
            scale = scale ** (1.0 - st.fp[PULL]) * target ** st.fp[PULL]
    order, point = policy_order(st, out[:16])
    frame = np.array([out[16], out[17], out[18], out[19], scale])
    fp = st.fp
    count = vertex_candidates(
        st.nodes[: st.cnt[N_NODES]], pts, ids, angles, i, order, point, frame,
        st.off if wide else st.best_off, True, floor, st.rtol if relaxed else st.tol, st.quads,
        st.info, st.rewards,
        True, target, fp[SIZE_W], st.incident, st.regular, fp[VALENCE_W], fp[FRONT_W],
    )  # fmt: skip
    st.cnt[CHECKS] += count
    for c in range(count):
        if st.info[c, 3] == 0:
            return c
    if not relaxed:
        _mark(st, k, i, floor <= 0.0, scale, point)
    return -1


# ---------------------------------------------------------------------------------- dead ends


@kernel
def _mark(st, k: int, i: int, full: bool, unit: float, point: np.ndarray) -> None:
    """``DeadEnds.mark``: vertex ``(k, i)`` dead, with the reach of its candidates."""
    pts, ids = st.pts[k], st.ids[k]
    n = len(pts)
    edges = np.empty(4)
    for t in range(4):
        a, b = (i + t - 2) % n, (i + t - 1) % n
        edges[t] = math.hypot(pts[a, 0] - pts[b, 0], pts[a, 1] - pts[b, 1])
    reach = max(
        3.0 * edges[2],
        edges[0] + edges[1],
        edges[2] + edges[3],
        unit * (math.hypot(point[0], point[1]) + 0.6),
        2.0 * unit,
    )
    node = ids[i]
    if node >= len(st.floor):
        size = max(2 * len(st.floor), node + 1)
        floor = np.zeros(size, dtype=np.bool_)
        fullf = np.zeros(size, dtype=np.bool_)
        floor[: len(st.floor)] = st.floor
        fullf[: len(st.full)] = st.full
        st.floor, st.full = floor, fullf
    st.floor[node] = True
    st.full[node] = st.full[node] or full
    m = st.cnt[N_DEAD]
    if m == len(st.dnodes):
        dnodes = np.empty(2 * m + 8, dtype=np.int64)
        dwhere = np.empty((2 * m + 8, 3))
        dnodes[:m], dwhere[:m] = st.dnodes[:m], st.dwhere[:m]
        st.dnodes, st.dwhere = dnodes, dwhere
    st.dnodes[m] = node
    st.dwhere[m, 0], st.dwhere[m, 1], st.dwhere[m, 2] = pts[i, 0], pts[i, 1], REACH_MARGIN * reach
    st.cnt[N_DEAD] = m + 1


@kernel
def _touch(st, quad: np.ndarray) -> None:
    """``DeadEnds.touch``: every dead vertex within reach of the cut ``quad`` alive again."""
    m = st.cnt[N_DEAD]
    if m == 0:
        return
    lo0, lo1 = quad[:, 0].min(), quad[:, 1].min()
    hi0, hi1 = quad[:, 0].max(), quad[:, 1].max()
    w = st.dwhere
    near = False
    for t in range(m):
        dx = max(max(lo0 - w[t, 0], w[t, 0] - hi0), 0.0)
        dy = max(max(lo1 - w[t, 1], w[t, 1] - hi1), 0.0)
        if dx * dx + dy * dy <= w[t, 2] * w[t, 2]:
            st.floor[st.dnodes[t]] = False
            st.full[st.dnodes[t]] = False
            near = True
    if not near:
        return
    kept = 0
    for t in range(m):  # a node revived anywhere is gone from every row
        if st.floor[st.dnodes[t]]:
            st.dnodes[kept] = st.dnodes[t]
            w[kept] = w[t]
            kept += 1
    st.cnt[N_DEAD] = kept


# ---------------------------------------------------------------------------------- the cut


@kernel
def _apply(st, c: int, k: int, i: int) -> None:
    """Candidate ``c`` of vertex ``(k, i)`` cut off, recorded, and the dead ends touched."""
    quad = st.quads[c].copy()
    row = st.info[c]
    t = st.cnt[N_NEW]
    if t == len(st.el):
        el = np.empty((2 * t + 16, 4), dtype=np.int64)
        rec = np.empty((2 * t + 16, 5), dtype=np.int64)
        rquads = np.empty((2 * t + 16, 4, 2))
        el[:t], rec[:t], rquads[:t] = st.el[:t], st.rec[:t], st.rquads[:t]
        st.el, st.rec, st.rquads = el, rec, rquads
    st.rec[t, 0], st.rec[t, 1], st.rec[t, 2] = k, i, row[0]
    st.rec[t, 3], st.rec[t, 4] = row[1], row[2]
    st.rquads[t] = quad
    st.cnt[R0 + row[0]] += 1
    _cut(st, k, i, row, quad)
    _touch(st, quad)


@kernel
def _cut(st, k: int, i: int, row: np.ndarray, quad: np.ndarray) -> None:
    """``Front.cut`` of the quad of ``row`` (``[rule, other 0, other 1, ..]``) at ``(k, i)``."""
    ids = st.ids[k]
    n = len(ids)
    before, after = _CHAIN[row[0], 0], _CHAIN[row[0], 1]
    length = before + after + 1
    start = (i - before) % n
    t = st.cnt[N_NEW]
    for j in range(length):
        st.el[t, j] = ids[(start + j) % n]
    others = np.empty(4 - length, dtype=np.int64)
    existing = np.empty(4 - length, dtype=np.bool_)
    fresh = 0
    for j in range(4 - length):
        existing[j] = row[1 + j] >= 0
        if existing[j]:
            others[j] = row[1 + j]
        else:
            others[j] = _add_node(st, quad[length + j, 0], quad[length + j, 1])
            fresh += 1
        st.el[t, length + j] = others[j]
    for j in range(4):
        st.incident[st.el[t, j]] += 1
    st.cnt[N_NEW] = t + 1
    flat, lengths, src = _remaining_from(ids, start, length, others, existing)
    old_angles = st.angles[k]
    slot = st.cnt[N_CUTS] % HISTORY
    st.h_ids[slot], st.h_angles[slot] = ids, old_angles
    h = st.h_meta[slot]
    h[0], h[1], h[2], h[3] = k, len(lengths), fresh, st.origin[k]
    st.cnt[N_CUTS] += 1
    _replace_loop(st, k, (flat, lengths, src), old_angles, fresh == 4 - length)
    if len(lengths) == 1 and fresh == 4 - length:
        # No split: only the run's ends and the new corners turn anew (Front.cut).
        first = (start + length - 1) % n
        st.angles[k] = spliced_angles(st.pts[k], old_angles, first, n - length + 2)


@kernel
def _replace_loop(st, k: int, loops, old_angles: np.ndarray, spliced: bool) -> None:
    """Loop ``k`` replaced by the loops ``(flat, lengths, src)`` holds end to end (``src``:
    each vertex's position in the old loop, -1 for a new corner); their angles are those
    :func:`_kept_angles` gives unless ``spliced`` (the caller splices them)."""
    flat, lengths, src = loops
    st.ids.pop(k)
    st.pts.pop(k)
    st.angles.pop(k)
    st.origin.pop(k)
    st.noclose.pop(k)
    at = 0
    for t in range(len(lengths)):
        lid = flat[at : at + lengths[t]].copy()
        pts = st.nodes[lid]
        st.ids.insert(k + t, lid)
        st.pts.insert(k + t, pts)
        if spliced:
            st.angles.insert(k + t, pts[:0, 0].copy())
        else:
            st.angles.insert(k + t, _kept_angles(pts, src[at : at + lengths[t]], old_angles))
        at += lengths[t]
        st.origin.insert(k + t, -1)
        st.noclose.insert(k + t, False)


@kernel
def _kept_angles(pts: np.ndarray, src: np.ndarray, old_angles: np.ndarray) -> np.ndarray:
    """:func:`freemesh.extraction.kernels.loop_angles` of a loop a cut left: a vertex whose
    neighbours are its neighbours in the old loop keeps its old angle (the same three points:
    the same float), the others are computed."""
    n, n_old = len(pts), len(old_angles)
    out = np.empty(n)
    for t in range(n):
        s = src[t]
        if s >= 0 and n_old >= 3:
            prev = src[t - 1 if t > 0 else n - 1]
            nxt = src[t + 1 if t + 1 < n else 0]
            if prev == (s - 1) % n_old and nxt == (s + 1) % n_old:
                out[t] = old_angles[s]
                continue
        out[t] = corner_angle(pts, t)
    return out


@kernel
def _remaining_from(ids, start: int, chain_len: int, others, existing):
    """:func:`freemesh.extraction.validity_kernels.remaining_loops` with, per vertex of the
    loops, its position in the old loop (-1 for a corner of the quad off the chain)."""
    n = len(ids)
    first = (start + chain_len - 1) % n
    m = n - chain_len + 2
    k = len(others)
    seq = np.empty(m + k, dtype=np.int64)
    pos = np.full(m + k, -1, dtype=np.int64)
    flags = np.zeros(m + k, dtype=np.bool_)
    for t in range(m):
        pos[t] = (first + t) % n
        seq[t] = ids[pos[t]]
    for t in range(k):
        seq[m + t] = others[k - 1 - t]
        flags[m + t] = existing[k - 1 - t]
    flat, lengths, src = _split_from(seq, flags, pos)
    keep = lengths > 2
    out_len = lengths[keep]
    out = np.empty(out_len.sum(), dtype=np.int64)
    out_src = np.empty(out_len.sum(), dtype=np.int64)
    at, dst = 0, 0
    for t in range(len(lengths)):
        if lengths[t] > 2:
            out[dst : dst + lengths[t]] = flat[at : at + lengths[t]]
            out_src[dst : dst + lengths[t]] = src[at : at + lengths[t]]
            dst += lengths[t]
        at += lengths[t]
    return out, out_len, out_src


@kernel
def _split_from(seq: np.ndarray, revisit: np.ndarray, pos: np.ndarray):
    """:func:`freemesh.extraction.validity_kernels.split_at_revisits`, ``pos`` carried along
    with ``seq`` (a copy of its steps: the same pieces in the same order)."""
    stack_s, stack_r, stack_p = [seq.copy()], [revisit.copy()], [pos.copy()]
    out_s, out_p = [], []
    while len(stack_s):
        s, r, p = stack_s.pop(), stack_r.pop(), stack_p.pop()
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
            out_p.append(p)
            continue
        r = r.copy()
        r[sb] = False
        a, b = min(sa, sb), max(sa, sb)
        stack_s.append(s[a:b].copy())
        stack_r.append(r[a:b].copy())
        stack_p.append(p[a:b].copy())
        stack_s.append(np.concatenate((s[b:], s[:a])))
        stack_r.append(np.concatenate((r[b:], r[:a])))
        stack_p.append(np.concatenate((p[b:], p[:a])))
    lengths = np.empty(len(out_s), dtype=np.int64)
    for q in range(len(out_s)):
        lengths[q] = len(out_s[q])
    flat = np.empty(lengths.sum(), dtype=np.int64)
    src = np.empty(lengths.sum(), dtype=np.int64)
    at = 0
    for q in range(len(out_s)):
        flat[at : at + lengths[q]] = out_s[q]
        src[at : at + lengths[q]] = out_p[q]
        at += lengths[q]
    return flat, lengths, src


@kernel
def _add_node(st, x: float, y: float) -> int:
    """``Front.add_node``: the node array doubles (at least 16) when full."""
    n = st.cnt[N_NODES]
    if n == len(st.nodes):
        grown = np.empty((max(16, 2 * n), 2))
        grown[:n] = st.nodes[:n]
        st.nodes = grown
        extra = len(grown) - len(st.incident)
        incident = np.zeros(len(st.incident) + extra, dtype=np.int64)
        regular = np.full(len(st.regular) + extra, 4, dtype=np.int64)
        incident[: len(st.incident)] = st.incident
        regular[: len(st.regular)] = st.regular
        st.incident, st.regular = incident, regular
    st.nodes[n, 0], st.nodes[n, 1] = x, y
    st.cnt[N_NODES] = n + 1
    return n
