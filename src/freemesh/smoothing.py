"""Mesh smoothing with the boundary fixed, never making a quad invalid.

``laplacian`` moves every free node to the mean of its edge neighbours (the paper's
post-processing); ``smart`` is the same move accepted only where it does not lower the worst
element quality around the node (a guarded "smart" Laplacian). Both are vectorised over all
nodes and iterate a fixed number of times; after every sweep any quad that would stop being
strictly convex has its nodes put back, so validity is kept by construction.

Quads are ``(Q, 4)`` node ids, counter-clockwise (conventions of :mod:`freemesh.geometry`).
"""

from __future__ import annotations

import numpy as np

from freemesh.quality import element_quality


def _edges(quads: np.ndarray) -> np.ndarray:
    e = np.concatenate([quads[:, [0, 1]], quads[:, [1, 2]], quads[:, [2, 3]], quads[:, [3, 0]]])
    e = np.sort(e, axis=1)
    return np.unique(e, axis=0)


def _convex_ok(nodes: np.ndarray, quads: np.ndarray, min_sine: float) -> np.ndarray:
    """Per quad: every corner turns left with sine above ``min_sine``."""
    q = nodes[quads]
    e = np.roll(q, -1, axis=1) - q
    prev = np.roll(e, 1, axis=1)
    cross = prev[..., 0] * e[..., 1] - prev[..., 1] * e[..., 0]
    norms = np.linalg.norm(prev, axis=-1) * np.linalg.norm(e, axis=-1)
    return np.all(cross > min_sine * norms, axis=1)


def smooth(
    nodes: np.ndarray,
    quads: np.ndarray,
    fixed: np.ndarray,
    method: str = "smart",
    iterations: int = 20,
    relax: float = 0.8,
    min_sine: float = 0.02,
) -> np.ndarray:
    """New node positions; ``fixed`` is a boolean mask of nodes that must not move."""
    if method == "none" or len(quads) == 0 or iterations <= 0:
        return nodes.copy()
    if method not in ("laplacian", "smart"):
        raise ValueError(f"unknown smoothing method {method!r}")
    x = np.array(nodes, dtype=np.float64)
    n = len(x)
    edges = _edges(quads)
    deg = np.bincount(edges.ravel(), minlength=n).astype(np.float64)
    free = ~np.asarray(fixed, dtype=bool) & (deg > 0)
    # quads around each node, for the smart test and the reverts
    node_quads = np.repeat(np.arange(len(quads)), 4)
    node_of = quads.ravel()
    for _ in range(iterations):
        acc = np.zeros_like(x)
        np.add.at(acc, edges[:, 0], x[edges[:, 1]])
        np.add.at(acc, edges[:, 1], x[edges[:, 0]])
        target = acc / np.maximum(deg, 1.0)[:, None]
        trial = x.copy()
        trial[free] = (1.0 - relax) * x[free] + relax * target[free]
        if method == "smart":
            q_old = element_quality(x[quads])
            q_new = element_quality(trial[quads])
            worst_old = np.full(n, np.inf)
            worst_new = np.full(n, np.inf)
            np.minimum.at(worst_old, node_of, q_old[node_quads])
            np.minimum.at(worst_new, node_of, q_new[node_quads])
            keep = worst_new < worst_old - 1e-12
            trial[keep] = x[keep]
        # Put back the nodes of every quad the sweep would make invalid, until none is.
        was_ok = _convex_ok(x, quads, min_sine)
        for _ in range(8):
            bad = ~_convex_ok(trial, quads, min_sine) & was_ok
            if not bad.any():
                break
            back = np.unique(quads[bad].ravel())
            trial[back] = x[back]
        else:
            trial = x
        if np.allclose(trial, x, rtol=0.0, atol=0.0):
            break
        x = trial
    return x
