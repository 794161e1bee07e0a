"""Mesh smoothing with the boundary fixed, never making a quad invalid.

``laplacian`` moves every free node towards the mean of its edge neighbours (the paper's
post-processing; the default); ``smart`` is the same move accepted only where it does not lower
the worst element quality around the node (a guarded "smart" Laplacian). Measured on seven
paper domains with a trained policy, plain Laplacian gave the better averages of all seven
metrics (and is 3x faster); an isoparametric (parallelogram-completing) smoother lowered taper
but spoiled the angles, and was dropped. Both move all free nodes at once (Jacobi sweeps) a
fixed number of times; after every sweep any quad that would stop being strictly convex (its
corners' sines above the floor, or above 0 for a quad already below the floor) has its nodes
put back, so validity is kept by construction. Optionally the quads still worst (scaled Jacobian
below ``optimize_below``) are optimised afterwards (:mod:`freemesh.extraction.worst_quads`): on
the validation domains it lifted the worst scaled Jacobian from 0.45 to 0.51 at no cost to the
averages.

The sweeps are compiled (numba, cached on disk by
:func:`~freemesh.geom.compiled.kernel`): each sums a node's neighbours in the order
the former numpy version's ``bincount`` did, so the positions are the same to the last bit, and
after the first check of all quads only the quads round nodes just put back are checked again
(nothing else changed), at about 0.1 microseconds per quad and sweep.

Quads are ``(Q, 4)`` node ids, counter-clockwise (conventions of :mod:`freemesh.geom.planar`).
"""

from __future__ import annotations

import numpy as np

from freemesh.extraction.worst_quads import optimize_worst
from freemesh.geom.compiled import kernel, quad_convex, quad_quality

#: Rounds of putting nodes back before a sweep is given up as a whole.
PUT_BACK_ROUNDS = 8
#: Passes of :func:`freemesh.extraction.worst_quads.optimize_worst` after the sweeps.
WORST_PASSES = 4


def smooth(
    nodes: np.ndarray,
    quads: np.ndarray,
    fixed: np.ndarray,
    method: str = "smart",
    iterations: int = 20,
    relax: float = 0.8,
    min_sine: float = 0.02,
    optimize_below: float = 0.0,
) -> np.ndarray:
    """New node positions; ``fixed`` is a boolean mask of nodes that must not move. With
    ``optimize_below`` > 0 the sweeps are followed by the optimisation of the quads whose scaled
    Jacobian is below it (:mod:`freemesh.extraction.worst_quads`)."""
    sweeps = method != "none" and iterations > 0
    if len(quads) == 0 or not (sweeps or optimize_below > 0.0):
        return nodes.copy()
    if method not in ("laplacian", "smart", "none"):
        raise ValueError(f"unknown smoothing method {method!r}")
    x = np.array(nodes, dtype=np.float64)
    quads = np.ascontiguousarray(quads, dtype=np.int64)
    n = len(x)
    # The edges, smaller node first, sorted (freemesh.geom.mesh.mesh_edges, by a 1-D key).
    sides = np.stack([quads.ravel(), np.roll(quads, -1, axis=1).ravel()], axis=1)
    sides = np.sort(sides, axis=1)
    sides = sides[sides[:, 0] != sides[:, 1]]
    key = np.unique(sides[:, 0] * n + sides[:, 1])
    a, b = key // n, key % n
    deg = np.bincount(a, minlength=n) + np.bincount(b, minlength=n)
    free = ~np.asarray(fixed, dtype=bool) & (deg > 0)
    # Each node's neighbours as bincount(a, x[b]) + bincount(b, x[a]) summed them: the larger
    # ones (edges by a, b ascending), then the smaller ones (edges by b, a ascending).
    up_ptr = np.concatenate([[0], np.cumsum(np.bincount(a, minlength=n))])
    order = np.argsort(b, kind="stable")
    down_ptr = np.concatenate([[0], np.cumsum(np.bincount(b, minlength=n))])
    # The quads round each node.
    node_of = quads.ravel()
    by_node = np.argsort(node_of, kind="stable")
    quad_ptr = np.concatenate([[0], np.cumsum(np.bincount(node_of, minlength=n))])
    if sweeps:
        x = _sweeps(
            x, quads, up_ptr, b, down_ptr, a[order], deg.astype(np.float64), free, quad_ptr,
            by_node // 4, method == "smart", iterations, relax, min_sine,
        )  # fmt: skip
    if optimize_below > 0.0:
        optimize_worst(x, quads, free, quad_ptr, by_node // 4, optimize_below, WORST_PASSES)
    return x


@kernel
def _convex(x, q, min_sine):
    return quad_convex(
        x[q[0], 0], x[q[0], 1], x[q[1], 0], x[q[1], 1],
        x[q[2], 0], x[q[2], 1], x[q[3], 0], x[q[3], 1], min_sine,
    )  # fmt: skip


@kernel
def _qualities(x, quads, out):
    for i in range(len(quads)):
        q = quads[i]
        out[i] = quad_quality(
            x[q[0], 0], x[q[0], 1], x[q[1], 0], x[q[1], 1],
            x[q[2], 0], x[q[2], 1], x[q[3], 0], x[q[3], 1],
        )  # fmt: skip


@kernel
def _sweeps(
    x, quads, up_ptr, up, down_ptr, down, deg, free, quad_ptr, quad_of, smart, iterations, relax,
    min_sine,
):  # fmt: skip
    n = len(x)
    nq = len(quads)
    ok = np.empty(nq, np.bool_)  # convex at the current positions
    for i in range(nq):
        ok[i] = _convex(x, quads[i], min_sine)
    trial = x.copy()
    conv = np.empty(nq, np.bool_)  # convex at the trial positions (as last checked)
    check = np.empty(nq, np.int64)
    reset = np.empty(4 * nq, np.int64)
    marked = np.zeros(nq, np.bool_)
    q_old = np.empty(nq)
    q_new = np.empty(nq)
    if smart:
        _qualities(x, quads, q_old)
    for _ in range(iterations):
        for i in range(n):
            trial[i, 0], trial[i, 1] = x[i, 0], x[i, 1]
            if not free[i]:
                continue
            for c in range(2):
                s_up = 0.0
                for j in range(up_ptr[i], up_ptr[i + 1]):
                    s_up += x[up[j], c]
                s_down = 0.0
                for j in range(down_ptr[i], down_ptr[i + 1]):
                    s_down += x[down[j], c]
                target = (s_up + s_down) / max(deg[i], 1.0)
                trial[i, c] = (1.0 - relax) * x[i, c] + relax * target
        if smart:  # put back every node whose worst quad would get worse
            _qualities(trial, quads, q_new)
            for i in range(n):
                if quad_ptr[i] == quad_ptr[i + 1]:
                    continue
                worst_old = np.inf
                worst_new = np.inf
                for j in range(quad_ptr[i], quad_ptr[i + 1]):
                    worst_old = min(worst_old, q_old[quad_of[j]])
                    worst_new = min(worst_new, q_new[quad_of[j]])
                if worst_new < worst_old - 1e-12:
                    trial[i, 0], trial[i, 1] = x[i, 0], x[i, 1]
        # Put back the nodes of every quad the sweep would make invalid, until none is: after
        # the first round only quads round the nodes just put back can have changed.
        for i in range(nq):
            check[i] = i
        n_check = nq
        settled = False
        for _ in range(PUT_BACK_ROUNDS):
            n_reset = 0
            for t in range(n_check):
                i = check[t]
                conv[i] = _convex(trial, quads[i], min_sine)
                # A quad already below the sine floor may not get worse than strictly convex.
                worse = not conv[i] and (
                    ok[i] or (_convex(x, quads[i], 0.0) and not _convex(trial, quads[i], 0.0))
                )
                if worse:
                    for k in range(4):
                        m = quads[i, k]
                        reset[n_reset] = m
                        n_reset += 1
            if n_reset == 0:
                settled = True
                break
            n_check = 0
            for t in range(n_reset):
                m = reset[t]
                trial[m, 0], trial[m, 1] = x[m, 0], x[m, 1]
                for j in range(quad_ptr[m], quad_ptr[m + 1]):
                    qi = quad_of[j]
                    if not marked[qi]:
                        marked[qi] = True
                        check[n_check] = qi
                        n_check += 1
            for t in range(n_check):
                marked[check[t]] = False
        if not settled:
            break  # trial = x: nothing moves, as the sweep after it would not either
        moved = False
        for i in range(n):
            if trial[i, 0] != x[i, 0] or trial[i, 1] != x[i, 1]:
                moved = True
                break
        if not moved:
            break
        x, trial = trial, x
        ok, conv = conv, ok
        if smart:
            _qualities(x, quads, q_old)
    return x
