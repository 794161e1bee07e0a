"""Compiled proposal, test and score of every candidate the mesher tries at one vertex.

Loops are arrays as :mod:`freemesh.extraction.kernels` states them; the candidates and their
order are those of :mod:`freemesh.extraction.mesher` (its module docstring).
"""

from __future__ import annotations

import math

import numpy as np

from freemesh.extraction.kernels import ALL, corner_angle, nearest_vertices, snap_position
from freemesh.extraction.validity_kernels import check_quad, remainder_ok
from freemesh.geom.compiled import kernel
from freemesh.geom.quality import quad_quality

#: (vertices of the chain before P_0, after P_0) for each rule (freemesh.extraction.rules.CHAIN).
#: :func:`new_edge_size_factor` leaves a front within this factor of the target size alone.
FRONT_SLACK = 1.5
_CHAIN = np.array([[1, 1], [1, 2], [2, 1], [0, 1]], dtype=np.int64)


@kernel
def candidate_capacity(n_offsets: int) -> int:
    """How many candidates :func:`vertex_candidates` proposes at most: the four rules, three
    per connection (four of them), two rules on every ring offset, the bisector and centroid."""
    return 4 + 12 + 2 * n_offsets + 4


@kernel
def _propose(
    pts: np.ndarray,
    ids: np.ndarray,
    i: int,
    rule: int,
    px: float,
    py: float,
    sx: float,
    sy: float,
    has_second: bool,
    snap: float,
    quad: np.ndarray,
    corner_ids: np.ndarray,
    corner_pos: np.ndarray,
    near: np.ndarray,
) -> float:
    """:func:`freemesh.extraction.rules.propose` into ``quad`` and ``corner_ids`` (new points
    as -1 - j), the corners' positions in the loop into ``corner_pos`` (-1: a new point);
    returns the local size (mean chain edge length). ``near``: the positions a new point may
    snap to (:func:`freemesh.extraction.kernels.snap_position`)."""
    n = len(pts)
    before, after = _CHAIN[rule, 0], _CHAIN[rule, 1]
    length = before + after + 1
    start = (i - before) % n
    for j in range(length):
        quad[j, 0], quad[j, 1] = pts[(start + j) % n, 0], pts[(start + j) % n, 1]
        corner_ids[j] = ids[(start + j) % n]
        corner_pos[j] = (start + j) % n
    for j in range(length, 4):
        corner_pos[j] = -1
    size = 0.0
    for j in range(length - 1):
        size += math.hypot(quad[j + 1, 0] - quad[j, 0], quad[j + 1, 1] - quad[j, 1])
    size /= length - 1
    if rule == 1 or rule == 2:
        return size
    news = np.empty((2, 2))
    news[0, 0], news[0, 1] = px, py
    count = 1
    if rule == 3:
        if has_second:
            news[1, 0], news[1, 1] = sx, sy
        else:
            news[1, 0], news[1, 1] = px + quad[0, 0] - quad[1, 0], py + quad[0, 1] - quad[1, 1]
        count = 2
    for j in range(count):
        at = snap_position(pts, ids, start, length, news[j, 0], news[j, 1], snap * size, near)
        if at >= 0:
            quad[length + j, 0], quad[length + j, 1] = pts[at, 0], pts[at, 1]
            corner_ids[length + j] = ids[at]
            corner_pos[length + j] = at
        else:
            quad[length + j, 0], quad[length + j, 1] = news[j, 0], news[j, 1]
            corner_ids[length + j] = -1 - j
    return size


#: Loops up to this long are tested against all their vertices and edges (:func:`near_sets`).
NEAR_MIN = 24


@kernel
def near_sets(pts: np.ndarray, i: int, plan: np.ndarray, tol: np.ndarray):
    """The loop positions a new point of the ``plan`` may snap to and the loop edges a
    candidate quad may come near, in order: those in a box round every planned point (and
    rule 3's second point) by the largest snap distance, and that box with the chain vertices
    ``P_l2 .. P_r2`` by the largest gap. A superset of what the tests would look at, so the
    results are those of a pass over the whole loop; for short loops, :data:`ALL`.

    The local sizes are mean chain edge lengths of the four edges round ``P_0``, so their
    largest is a bound for every rule's; the boxes are widened by a relative margin."""
    n = len(pts)
    if n <= NEAR_MIN:
        return ALL, ALL
    emax = 0.0
    for t in range(-2, 2):
        a, b = (i + t) % n, (i + t + 1) % n
        emax = max(emax, math.hypot(pts[b, 0] - pts[a, 0], pts[b, 1] - pts[a, 1]))
    lo_x, lo_y, hi_x, hi_y = np.inf, np.inf, -np.inf, -np.inf
    p0x, p0y = pts[i, 0], pts[i, 1]
    r1x, r1y = pts[(i + 1) % n, 0], pts[(i + 1) % n, 1]
    for k in range(len(plan)):
        xs = (plan[k, 1], plan[k, 3] if plan[k, 5] > 0.0 else plan[k, 1] + p0x - r1x)
        ys = (plan[k, 2], plan[k, 4] if plan[k, 5] > 0.0 else plan[k, 2] + p0y - r1y)
        count = 2 if int(plan[k, 0]) == 3 else 1
        for c in range(count):
            lo_x, hi_x = min(lo_x, xs[c]), max(hi_x, xs[c])
            lo_y, hi_y = min(lo_y, ys[c]), max(hi_y, ys[c])
    pad = 1.001 * tol[5] * emax + 1e-9 * (hi_x - lo_x + hi_y - lo_y + emax)
    lo_x, lo_y, hi_x, hi_y = lo_x - pad, lo_y - pad, hi_x + pad, hi_y + pad
    near = np.empty(n, dtype=np.int64)
    m = 0
    for j in range(n):
        if lo_x <= pts[j, 0] <= hi_x and lo_y <= pts[j, 1] <= hi_y:
            near[m] = j
            m += 1
    for t in range(-2, 3):
        a = (i + t) % n
        lo_x, hi_x = min(lo_x, pts[a, 0]), max(hi_x, pts[a, 0])
        lo_y, hi_y = min(lo_y, pts[a, 1]), max(hi_y, pts[a, 1])
    pad = 1.001 * tol[4] * emax + 1e-9 * (hi_x - lo_x + hi_y - lo_y + emax)
    lo_x, lo_y, hi_x, hi_y = lo_x - pad, lo_y - pad, hi_x + pad, hi_y + pad
    edges = np.empty(n, dtype=np.int64)
    count = 0
    for e in range(n):
        f = e + 1 if e + 1 < n else 0
        ax, ay, bx, by = pts[e, 0], pts[e, 1], pts[f, 0], pts[f, 1]
        if min(ax, bx) > hi_x or min(ay, by) > hi_y or max(ax, bx) < lo_x or max(ay, by) < lo_y:
            continue
        edges[count] = e
        count += 1
    return near[:m], edges[:count]


@kernel
def _reward(q: np.ndarray, rem: np.ndarray) -> float:
    """Eq. 18 for a valid quad from its junction angles (``rem``, count in ``rem[7]``)."""
    eta_e = quad_quality(q)
    count = int(rem[7])
    if count <= 0:
        eta_b = 1.0
    elif count == 2:
        t1 = min(max(math.degrees(rem[0]), 0.0), 60.0) / 60.0
        t2 = min(max(math.degrees(rem[1]), 0.0), 60.0) / 60.0
        eta_b = math.sqrt(t1 * t2)
    else:
        prod = 1.0
        for k in range(count):
            prod *= min(max(math.degrees(rem[k]), 0.0), 60.0) / 60.0
        eta_b = prod ** (1.0 / count)
    return math.sqrt(eta_e * eta_b)


@kernel
def vertex_candidates(
    nodes: np.ndarray,
    pts: np.ndarray,
    ids: np.ndarray,
    angles: np.ndarray,
    i: int,
    ranking: np.ndarray,
    point: np.ndarray,
    frame: np.ndarray,
    offsets: np.ndarray,
    full: bool,
    stop_floor: float,
    tol: np.ndarray,
    quads: np.ndarray,
    info: np.ndarray,
    rewards: np.ndarray,
    best_only: bool,
    size_target: float,
    size_weight: float,
    incident: np.ndarray,
    regular: np.ndarray,
    valence_weight: float,
    front_size_weight: float,
) -> int:
    """The mesher's candidates at vertex ``i`` in its fixed order (module docstring of
    :mod:`freemesh.extraction.mesher`), each proposed, checked (tests 1-5) and scored (eq. 18).

    ``ranking`` is the policy's rule order and ``point`` its local point; ``frame`` the local
    frame ``[ox, oy, cos, sin, scale]``; ``offsets`` the ring offsets (local units) tried when
    ``full``; ``tol`` ``[min_sine, min_area_ratio, min_area, min_junction (rad), min_gap,
    snap]``. Candidate ``c`` goes to ``quads[c]``, ``info[c] = [rule, other node 0, other node 1
    (-1: a new point), reason code (0: valid)]`` and ``rewards[c]``. Evaluation stops after the
    first valid candidate whose reward reaches ``stop_floor`` (give ``inf`` to evaluate all).
    With ``best_only`` the valid candidates whose reward reaches ``stop_floor`` compete by
    their reward times :func:`size_factor` (``size_target``, ``size_weight``) and
    :func:`valence_factor` (``incident``, ``regular``, ``valence_weight``); only the winner
    is marked valid (code 0), the others not chosen (code 11: untested because their bound was
    below the winner's score, or beaten; reward 0 if untested). Returns the number of
    candidates written.
    """
    n = len(pts)
    ox, oy, c, s, d = frame[0], frame[1], frame[2], frame[3], frame[4]
    gx = ox + d * (c * point[0] - s * point[1])
    gy = oy + d * (s * point[0] + c * point[1])
    corner_ids = np.empty(4, dtype=np.int64)
    corner_pos = np.empty(4, dtype=np.int64)
    rem = np.empty(8)
    # (rule, x, y, second x, second y, has second) of every candidate, in order.
    plan = np.empty((candidate_capacity(len(offsets)), 6))
    m = 0
    for r in ranking:
        plan[m, 0], plan[m, 1], plan[m, 2], plan[m, 5] = r, gx, gy, 0.0
        m += 1
    # Connections to the nearest vertices of the same loop, within two local sizes.
    for j in nearest_vertices(pts, i, 4, 2.0 * d):
        w0, w1 = pts[j, 0], pts[j, 1]
        nx, ny = pts[(j + 1) % n, 0], pts[(j + 1) % n, 1]
        bx, by = pts[(j - 1) % n, 0], pts[(j - 1) % n, 1]
        plan[m, 0], plan[m, 1], plan[m, 2], plan[m, 5] = 0.0, w0, w1, 0.0
        plan[m + 1, 0], plan[m + 1, 1], plan[m + 1, 2] = 3.0, w0, w1
        plan[m + 1, 3], plan[m + 1, 4], plan[m + 1, 5] = nx, ny, 1.0
        plan[m + 2, 0], plan[m + 2, 1], plan[m + 2, 2] = 3.0, bx, by
        plan[m + 2, 3], plan[m + 2, 4], plan[m + 2, 5] = w0, w1, 1.0
        m += 3
    if full:
        for r in ranking:
            if r != 0 and r != 3:
                continue
            for k in range(len(offsets)):
                lx, ly = point[0] + offsets[k, 0], point[1] + offsets[k, 1]
                plan[m, 0] = r
                plan[m, 1] = ox + d * (c * lx - s * ly)
                plan[m, 2] = oy + d * (s * lx + c * ly)
                plan[m, 5] = 0.0
                m += 1
        # Points along the bisector of the corner at P_0, and for small loops the centroid.
        half = 0.5 * angles[i]
        for dist in (0.6, 0.9, 1.2):
            lx, ly = math.cos(half) * dist, math.sin(half) * dist
            plan[m, 0] = 0.0
            plan[m, 1] = ox + d * (c * lx - s * ly)
            plan[m, 2] = oy + d * (s * lx + c * ly)
            plan[m, 5] = 0.0
            m += 1
        if n <= 8:
            cx, cy = 0.0, 0.0
            for j in range(n):
                cx += pts[j, 0]
                cy += pts[j, 1]
            plan[m, 0], plan[m, 1], plan[m, 2], plan[m, 5] = 0.0, cx / n, cy / n, 0.0
            m += 1
    sizes = np.empty(m)
    bounds = np.empty(m)
    factors = np.ones(m)
    near, edges = near_sets(pts, i, plan[:m], tol)
    for k in range(m):
        rule = int(plan[k, 0])
        quad = quads[k]
        sizes[k] = _propose(
            pts, ids, i, rule, plan[k, 1], plan[k, 2], plan[k, 3], plan[k, 4],
            plan[k, 5] > 0.0, tol[5], quad, corner_ids, corner_pos, near,
        )
        length = _CHAIN[rule, 0] + _CHAIN[rule, 1] + 1
        info[k, 0] = rule
        info[k, 1] = corner_ids[length] if length < 4 and corner_ids[length] >= 0 else -1
        info[k, 2] = corner_ids[length + 1] if length < 3 and corner_ids[length + 1] >= 0 else -1
        rewards[k] = 0.0
        if best_only:
            factors[k] = score_factor(
                quad, (corner_ids, corner_pos, length), angles, (incident, regular),
                (size_target, size_weight, valence_weight, front_size_weight), length <= n,
            )  # fmt: skip
            # Eq. 18 is at most sqrt(eta_e) (eta_b <= 1): a bound from the quad alone.
            bounds[k] = math.sqrt(quad_quality(quad)) * factors[k] if length <= n else -1.0
            info[k, 3] = 11
            continue
        info[k, 3] = _test(nodes, pts, ids, angles, i, info[k], quad, sizes[k], tol, rem, edges)
        if info[k, 3] == 0:
            rewards[k] = _reward(quad, rem)
            if rewards[k] >= stop_floor:
                return k + 1
    if best_only:
        # Branch and bound: test in order of the bound, stop once no bound can beat the best
        # score found; the result is the best valid candidate (the first of equals), as
        # testing every one would give, with far fewer tests where the front is long.
        order = np.argsort(-bounds, kind="mergesort")
        best_s, best_k = -1.0, m
        for t in range(m):
            k = order[t]
            if bounds[k] < 0.0 or bounds[k] < best_s:
                break
            code = _test(
                nodes, pts, ids, angles, i, info[k], quads[k], sizes[k], tol, rem, edges
            )
            if code != 0:
                info[k, 3] = code
                continue
            rewards[k] = _reward(quads[k], rem)
            if rewards[k] < stop_floor:
                continue  # valid but below the floor: not chosen (stays 11)
            score = rewards[k] * factors[k]
            if score > best_s or (score == best_s and k < best_k):
                best_s, best_k = score, k
        if best_k < m:
            info[best_k, 3] = 0
        for k in range(m):
            if info[k, 3] == 11 and bounds[k] < 0.0:
                info[k, 3] = 10
    return m


@kernel
def score_factor(quad, corners, angles, counts, weights, on_loop: bool) -> float:
    """The scorer: what a candidate's eq. 18 reward is multiplied by when candidates compete
    (``choose: best``): :func:`valence_factor` (when the chain fits the loop, ``on_loop``)
    times :func:`size_factor` times :func:`new_edge_size_factor`. The one place where
    candidates are weighed, so that a learned scorer replaces this function alone; the branch
    and bound of :func:`vertex_candidates` stays exact for any factor that is not negative
    and is known before the validity tests (it multiplies both the bound ``sqrt(eta_e)`` and
    the reward). ``corners`` is ``(corner_ids, corner_pos, chain length)`` as
    :func:`_propose` leaves them, ``counts`` the front's ``(incident, regular)``, ``weights``
    ``(size target, size weight, valence weight, front size weight)``."""
    corner_ids, corner_pos, length = corners
    incident, regular = counts
    target, size_weight, valence_weight, front_size_weight = weights
    factor = 1.0
    if valence_weight != 0.0 and on_loop:
        factor = valence_factor(
            quad, corner_ids, corner_pos, length, angles, incident, regular, valence_weight
        )
    factor *= size_factor(quad, target, size_weight)
    factor *= new_edge_size_factor(quad, length, target, front_size_weight)
    return factor


@kernel
def new_edge_size_factor(quad: np.ndarray, length: int, target: float, weight: float) -> float:
    """How far the front the quad leaves behind (its edges off the chain: ``length - 1`` to the
    last corner and back to the first) is from the target size: ``(slack * t / L) ** weight``
    when their mean length ``L`` is over ``slack * t``, ``(slack * L / t) ** weight`` when under
    ``t / slack``, else 1 (``slack`` is :data:`FRONT_SLACK`).

    Where a strip of the region ends in a front edge several sizes long, every rule at its
    corners spans that edge, and eq. 18 (which likes the rectangles) keeps slicing the strip
    whole as it widens: quads six sizes tall in a widening wedge. This term makes the slices
    that carry the long edge on lose to the quads that halve it."""
    if weight == 0.0 or target <= 0.0:
        return 1.0
    total, count = 0.0, 0
    for j in range(length - 1, 4):
        a, b = j, (j + 1) % 4
        total += math.hypot(quad[b, 0] - quad[a, 0], quad[b, 1] - quad[a, 1])
        count += 1
    # Within a factor FRONT_SLACK of the target the front is as good as the target's.
    return _fidelity(total / count, target, weight, FRONT_SLACK)


@kernel
def size_factor(quad: np.ndarray, target: float, weight: float) -> float:
    """``(min(L, t) / max(L, t)) ** weight`` for the quad's mean edge length ``L`` and the
    target size ``t`` (1 when either is 0): how far the quad is from the size asked for."""
    if weight == 0.0 or target <= 0.0:
        return 1.0
    length = 0.0
    for j in range(4):
        length += math.hypot(quad[(j + 1) % 4, 0] - quad[j, 0], quad[(j + 1) % 4, 1] - quad[j, 1])
    return _fidelity(0.25 * length, target, weight, 1.0)


@kernel
def _fidelity(length: float, target: float, weight: float, slack: float) -> float:
    """``(slack * t / L) ** weight`` for ``L`` over ``slack * t``, ``(slack * L / t) ** weight``
    for ``L`` under ``t / slack``, else 1 (``slack`` 1: ``(min / max) ** weight``); 0 for no
    length."""
    if length <= 0.0:
        return 0.0
    if length > target * slack:
        return (target * slack / length) ** weight
    if length * slack < target:
        return (length * slack / target) ** weight
    return 1.0


@kernel
def valence_factor(
    quad: np.ndarray,
    corner_ids: np.ndarray,
    corner_pos: np.ndarray,
    length: int,
    angles: np.ndarray,
    incident: np.ndarray,
    regular: np.ndarray,
    weight: float,
) -> float:
    """``exp(-weight * d)``, ``d`` the change the quad makes to how far its existing corners are
    from a regular valence: regularity in the choice between valid candidates.

    A front node with ``k`` incident elements and front angle ``theta`` is ``|k + theta / 90° -
    regular|`` from regular (``regular[node]``: 4 inside): the angle it has left should hold as
    many quarter turns as it lacks elements. The quad closes its chain's inner corners (they end
    with ``k + 1``, exactly) and adds one element to the others, whose angle shrinks by the
    quad's corner there: ``d`` sums the change over the existing corners (new points, with
    ``360° - corner`` left for three more elements, are left out). Measured on the validation
    and test domains (policy alone), this continuous form cut singularity 55.8 -> 30.9 at weight
    0.2, element quality 0.932 -> 0.933; rounding ``theta / 90°`` to whole elements (paving's
    row-end and corner classes) cut it to 47.7 only, at weight 0.03, and larger weights lost
    shape.
    """
    quarter = 0.5 * math.pi
    d = 0.0
    for j in range(4):
        node, p = corner_ids[j], corner_pos[j]
        if node < 0 or p < 0:
            continue
        k, want, theta = incident[node], regular[node], angles[p]
        before = abs(k + theta / quarter - want)
        if 0 < j < length - 1:
            after = abs(k + 1 - want)
        else:
            left = max(theta - corner_angle(quad, j), 0.0)
            after = abs(k + 1 + left / quarter - want)
        d += after - before
    return math.exp(-weight * d)


@kernel
def _test(nodes, pts, ids, angles, i, row, quad, size, tol, rem, edges) -> int:
    """Tests 1-5 of one proposed candidate (``row``: its ``info`` row); its reason code (0:
    valid); ``rem`` receives its junction angles; ``edges`` the front edges that may be near
    (:func:`near_sets`)."""
    n = len(pts)
    rule = row[0]
    length = _CHAIN[rule, 0] + _CHAIN[rule, 1] + 1
    if length > n:
        return 10
    start = (i - _CHAIN[rule, 0]) % n
    min_area = max(tol[1] * size * size, tol[2])
    corner_ids = np.empty(4, dtype=np.int64)
    for j in range(length):
        corner_ids[j] = ids[(start + j) % n]
    for j in range(4 - length):  # as _propose numbers them: an existing node, or new -1 - j
        corner_ids[length + j] = row[1 + j] if row[1 + j] >= 0 else -1 - j
    code = check_quad(
        pts, ids, angles, start, length, quad, corner_ids, tol[0], min_area, tol[3],
        tol[4] * size, rem, edges,
    )
    if code == 0 and n != length:
        code = remainder_ok(nodes, ids, start, length, quad, corner_ids, tol[0])
    return code


