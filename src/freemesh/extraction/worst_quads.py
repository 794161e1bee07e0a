"""Optimisation of the worst quads: their free nodes moved to raise the least scaled Jacobian
round them (a local max-min search), the boundary fixed, never inverting a quad.

Laplacian smoothing (:mod:`freemesh.extraction.smoothing`) moves every node to its neighbours'
mean: good on average, blind to the one quad it leaves with a 20° corner. This pass takes the
quads whose scaled Jacobian (Verdict's: the least corner sine, :func:`corner_sj` here and
:func:`freemesh.assess.metrics.scaled_jacobian` there) is below ``below`` and, for each free
node of theirs in turn, searches a pattern of eight moves round it, halving the step when none
helps, for the place where the least scaled Jacobian of the quads round the node is largest. A
move is taken only when that least value rises, so no quad round the node ends below where the
worst of them started and none is inverted (a convex quad's corner sines are all positive).
Passes repeat over the quads still below ``below`` until one moves nothing.

Quads are ``(Q, 4)`` node ids, counter-clockwise (conventions of :mod:`freemesh.geom.planar`);
``quad_ptr``/``quad_of`` list the quads round each node (CSR, as
:func:`freemesh.extraction.smoothing.smooth` builds them).
"""

from __future__ import annotations

import math

import numpy as np

from freemesh.geom.compiled import kernel

#: Halvings of the step before a node's search stops.
HALVINGS = 6
#: Moves taken per node and pass at most.
MOVES_PER_NODE = 24


@kernel
def corner_sj(x: np.ndarray, q: np.ndarray) -> float:
    """The scaled Jacobian of quad ``q`` at positions ``x``: its least corner sine, signed (0
    when an edge has no length)."""
    worst = 1.0
    for k in range(4):
        a, b, c = q[(k + 3) % 4], q[k], q[(k + 1) % 4]
        ex, ey = x[c, 0] - x[b, 0], x[c, 1] - x[b, 1]
        px, py = x[b, 0] - x[a, 0], x[b, 1] - x[a, 1]
        la, lb = math.hypot(px, py), math.hypot(ex, ey)
        if la <= 0.0 or lb <= 0.0:
            return 0.0
        worst = min(worst, (px * ey - py * ex) / (la * lb))
    return worst


@kernel
def _least_round(x, quads, node, quad_ptr, quad_of) -> float:
    worst = 1.0
    for j in range(quad_ptr[node], quad_ptr[node + 1]):
        worst = min(worst, corner_sj(x, quads[quad_of[j]]))
    return worst


@kernel
def optimize_worst(
    x: np.ndarray,
    quads: np.ndarray,
    free: np.ndarray,
    quad_ptr: np.ndarray,
    quad_of: np.ndarray,
    below: float,
    passes: int,
) -> int:
    """Move the free nodes of the quads below ``below`` in place (module docstring); returns
    the number of moves taken."""
    nq = len(quads)
    dirs = np.empty((8, 2))
    for k in range(8):
        dirs[k, 0], dirs[k, 1] = math.cos(k * math.pi / 4), math.sin(k * math.pi / 4)
    seen = np.zeros(len(x), np.bool_)
    todo = np.empty(len(x), np.int64)
    moves = 0
    for _ in range(passes):
        n_todo = 0
        for i in range(nq):
            if corner_sj(x, quads[i]) >= below:
                continue
            for k in range(4):
                m = quads[i, k]
                if free[m] and not seen[m]:
                    seen[m] = True
                    todo[n_todo] = m
                    n_todo += 1
        moved = 0
        for t in range(n_todo):
            m = todo[t]
            seen[m] = False
            # The step: a quarter of the mean length of the edges round the node.
            length, count = 0.0, 0
            for j in range(quad_ptr[m], quad_ptr[m + 1]):
                q = quads[quad_of[j]]
                for k in range(4):
                    a, b = q[k], q[(k + 1) % 4]
                    if a == m or b == m:
                        length += math.hypot(x[a, 0] - x[b, 0], x[a, 1] - x[b, 1])
                        count += 1
            step = 0.25 * length / max(count, 1)
            best = _least_round(x, quads, m, quad_ptr, quad_of)
            halvings, taken = 0, 0
            while halvings < HALVINGS and taken < MOVES_PER_NODE:
                ox, oy = x[m, 0], x[m, 1]
                best_k, best_v = -1, best
                for k in range(8):
                    x[m, 0], x[m, 1] = ox + step * dirs[k, 0], oy + step * dirs[k, 1]
                    v = _least_round(x, quads, m, quad_ptr, quad_of)
                    if v > best_v + 1e-12:
                        best_k, best_v = k, v
                if best_k < 0:
                    x[m, 0], x[m, 1] = ox, oy
                    step *= 0.5
                    halvings += 1
                    continue
                x[m, 0], x[m, 1] = ox + step * dirs[best_k, 0], oy + step * dirs[best_k, 1]
                best = best_v
                taken += 1
            moves += taken
            moved += taken
        if moved == 0:
            break
    return moves
