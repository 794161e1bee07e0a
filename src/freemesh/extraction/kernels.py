"""Compiled kernels of element extraction over one loop's arrays: angles, the state, snapping,
nearby vertices, the least angles, the policy's forward pass.

A loop is given as ``pts`` ``(n, 2)`` float64 — its vertices in order, counter-clockwise, the
region on the left (:mod:`freemesh.extraction.front`) — with ``ids`` ``(n,)`` int64, their node
ids (a node visited twice, on a cut line, appears twice), and ``angles`` ``(n,)``, the interior
angles in radians in ``(0, 2 pi]``. Vertex ``i``'s successor is ``(i + 1) % n``; edge ``i`` runs
from vertex ``i`` to vertex ``i + 1``. These are the mesher's inner loop — one call per
observation or query, a single pass over the loop at most — so that a step costs microseconds
and not a chain of numpy calls; :mod:`freemesh.extraction.validity_kernels` tests candidates and
:mod:`freemesh.extraction.candidate_kernels` proposes them.
"""

from __future__ import annotations

import math

import numpy as np

from freemesh.extraction.fan import sector_of
from freemesh.geom.compiled import kernel

TWO_PI = 2.0 * math.pi
#: ``near`` of :func:`snap_position`: every position of the loop.
ALL = np.full(1, -1, dtype=np.int64)


@kernel
def loop_angles(pts: np.ndarray) -> np.ndarray:
    """Interior angle at every vertex of a CCW loop (:func:`freemesh.geom.planar.interior_angles`):
    swept counter-clockwise from the edge to the next vertex to the edge to the previous one."""
    n = len(pts)
    out = np.empty(n)
    for i in range(n):
        out[i] = corner_angle(pts, i)
    return out


@kernel
def corner_angle(pts: np.ndarray, i: int) -> float:
    """The interior angle at vertex ``i`` of a CCW loop or quad (:func:`loop_angles`)."""
    n = len(pts)
    j, h = (i + 1) % n, (i - 1) % n
    nx, ny = pts[j, 0] - pts[i, 0], pts[j, 1] - pts[i, 1]
    px, py = pts[h, 0] - pts[i, 0], pts[h, 1] - pts[i, 1]
    ang = math.atan2(nx * py - ny * px, nx * px + ny * py)
    return ang + TWO_PI if ang <= 0.0 else ang


@kernel
def spliced_angles(pts: np.ndarray, old_angles: np.ndarray, first: int, m: int) -> np.ndarray:
    """:func:`loop_angles` of a loop that is the run of ``m`` vertices of an old loop from
    position ``first`` on, followed by new vertices: inside the run the old angles are kept,
    only its two ends and the new vertices are computed (a cut changes a loop only there)."""
    n = len(pts)
    n_old = len(old_angles)
    out = np.empty(n)
    for t in range(1, m - 1):
        out[t] = old_angles[(first + t) % n_old]
    for t in range(n):
        if t == 0 or t >= m - 1:
            out[t] = corner_angle(pts, t)
    return out


@kernel
def fan_points(pts: np.ndarray, i: int, width: float, radius: float, n: int) -> np.ndarray:
    """The fan points ``P_theta1..n`` at vertex ``i`` (:mod:`freemesh.extraction.fan`): vertices
    of the same loop other than ``P_l2 .. P_r2`` within ``radius * |P_0 P_r1|``."""
    m = len(pts)
    p0x, p0y = pts[i, 0], pts[i, 1]
    ax, ay = pts[(i + 1) % m, 0] - p0x, pts[(i + 1) % m, 1] - p0y
    r = radius * math.hypot(ax, ay)
    best = np.full(n, np.inf)
    which = np.full(n, -1)
    for j in range(m):
        offset = j - i if j >= i else j - i + m  # (j - i) % m without a division
        if offset <= 2 or offset >= m - 2:
            continue
        dx, dy = pts[j, 0] - p0x, pts[j, 1] - p0y
        if abs(dx) > r or abs(dy) > r:
            continue
        dist, s = sector_of(ax, ay, width, r, dx, dy, n)
        if s >= 0 and dist < best[s]:
            best[s] = dist
            which[s] = j
    out = np.empty((n, 2))
    theta0 = math.atan2(ay, ax)
    for s in range(n):
        if which[s] >= 0:
            out[s, 0], out[s, 1] = pts[which[s], 0], pts[which[s], 1]
        else:
            t = theta0 + (s + 0.5) * width / n
            out[s, 0], out[s, 1] = p0x + r * math.cos(t), p0y + r * math.sin(t)
    return out


@kernel
def observe(pts: np.ndarray, i: int, width: float, radius: float) -> np.ndarray:
    """``S_t`` at vertex ``i`` in its local frame (eq. 2, 13) followed by the frame:
    ``[16 state numbers, origin x, origin y, cos, sin, scale]``."""
    m = len(pts)
    raw = np.empty((8, 2))
    for k in range(5):
        q = (i - 2 + k) % m
        raw[k, 0], raw[k, 1] = pts[q, 0], pts[q, 1]
    raw[5:] = fan_points(pts, i, width, radius, 3)
    ox, oy = raw[2, 0], raw[2, 1]
    vx, vy = raw[3, 0] - ox, raw[3, 1] - oy
    d = math.hypot(vx, vy)
    c, s = vx / d, vy / d
    out = np.empty(21)
    for k in range(8):
        rx, ry = (raw[k, 0] - ox) / d, (raw[k, 1] - oy) / d
        out[2 * k] = c * rx + s * ry
        out[2 * k + 1] = -s * rx + c * ry
    out[16], out[17], out[18], out[19], out[20] = ox, oy, c, s, d
    return out


@kernel
def snap_position(
    pts: np.ndarray,
    ids: np.ndarray,
    start: int,
    chain_len: int,
    qx: float,
    qy: float,
    tol: float,
    near: np.ndarray,
) -> int:
    """The position of the loop vertex nearest to ``(qx, qy)`` within ``tol`` that is not on the
    chain and whose node the loop visits once; -1 if there is none. ``near``: the positions
    that may be within ``tol``, in order (``ALL``: every one; a node's visits share a place, so
    all of them are in ``near`` if one is)."""
    n = len(pts)
    every = len(near) == 1 and near[0] < 0
    m = n if every else len(near)
    best, at = np.inf, -1
    for t in range(m):
        j = t if every else near[t]
        if (j - start) % n < chain_len:
            continue
        dx, dy = pts[j, 0] - qx, pts[j, 1] - qy
        d2 = dx * dx + dy * dy
        if d2 < best:
            best, at = d2, j
    if at < 0 or best > tol * tol:
        return -1
    node = ids[at]
    count = 0
    for t in range(m):
        if ids[t if every else near[t]] == node:
            count += 1
    return at if count == 1 else -1


@kernel
def nearest_vertices(pts: np.ndarray, i: int, k: int, reach: float) -> np.ndarray:
    """Positions of the ``k`` loop vertices nearest to vertex ``i`` within ``reach`` (not
    ``P_l2 .. P_r2``), nearest first (ties to the lower position)."""
    n = len(pts)
    best_d = np.full(k, np.inf)
    best_j = np.full(k, -1)
    px, py = pts[i, 0], pts[i, 1]
    for j in range(n):
        offset = j - i if j >= i else j - i + n  # (j - i) % n without a division
        if offset <= 2 or offset >= n - 2:
            continue
        dx, dy = pts[j, 0] - px, pts[j, 1] - py
        # hypot(dx, dy) >= max(|dx|, |dy|) (within an ulp): a vertex whose larger coordinate
        # difference is beyond the reach or the k-th distance with a margin is skipped
        # unmeasured, as the test below would skip it.
        box = max(abs(dx), abs(dy)) * (1.0 - 1e-9)
        if box > reach or box > best_d[k - 1]:
            continue
        d = math.hypot(dx, dy)
        if d > reach or d >= best_d[k - 1]:
            continue
        s = k - 1
        while s > 0 and best_d[s - 1] > d:
            best_d[s], best_j[s] = best_d[s - 1], best_j[s - 1]
            s -= 1
        best_d[s], best_j[s] = d, j
    count = 0
    while count < k and best_j[count] >= 0:
        count += 1
    return best_j[:count].copy()


@kernel
def lowest(values: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` smallest values in ascending order, ties to the lower index (what
    repeated ``argmin`` with the chosen ones excluded gives)."""
    k = min(k, len(values))
    best = np.full(k, np.inf)
    at = np.full(k, -1)
    for j in range(len(values)):
        v = values[j]
        if at[k - 1] >= 0 and v >= best[k - 1]:
            continue
        s = k - 1
        while s > 0 and (at[s - 1] < 0 or best[s - 1] > v):
            best[s], at[s] = best[s - 1], at[s - 1]
            s -= 1
        best[s], at[s] = v, j
    return at


@kernel
def mlp_forward(x: np.ndarray, params: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """A ReLU network's output for one input: layer ``k`` maps ``sizes[k]`` to ``sizes[k+1]``
    values with its weights ``(sizes[k], sizes[k+1])`` then bias, flattened in that order into
    ``params``; the last layer is linear.

    Each output is its bias plus the products of the nonzero inputs, added in the inputs'
    order; four inputs are taken per pass over the outputs (the same sums, a quarter of the
    loads and stores)."""
    h = x.copy()
    at = 0
    layers = len(sizes) - 1
    for k in range(layers):
        a, b = sizes[k], sizes[k + 1]
        out = params[at + a * b : at + a * b + b].copy()
        nonzero = np.empty(a, dtype=np.int64)
        count = 0
        for r in range(a):
            if h[r] != 0.0:
                nonzero[count] = r
                count += 1
        t = 0
        while t + 4 <= count:  # row slices: no index arithmetic in the inner loop
            w0 = params[at + nonzero[t] * b : at + nonzero[t] * b + b]
            w1 = params[at + nonzero[t + 1] * b : at + nonzero[t + 1] * b + b]
            w2 = params[at + nonzero[t + 2] * b : at + nonzero[t + 2] * b + b]
            w3 = params[at + nonzero[t + 3] * b : at + nonzero[t + 3] * b + b]
            h0, h1, h2, h3 = h[nonzero[t]], h[nonzero[t + 1]], h[nonzero[t + 2]], h[nonzero[t + 3]]
            for col in range(b):
                out[col] = out[col] + h0 * w0[col] + h1 * w1[col] + h2 * w2[col] + h3 * w3[col]
            t += 4
        while t < count:
            hr, w = h[nonzero[t]], params[at + nonzero[t] * b : at + nonzero[t] * b + b]
            for col in range(b):
                out[col] += hr * w[col]
            t += 1
        at += a * b + b
        if k < layers - 1:
            for col in range(b):
                if out[col] < 0.0:
                    out[col] = 0.0
        h = out
    return h
