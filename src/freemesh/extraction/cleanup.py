"""Topological clean-up of an all-quad mesh: fewer irregular nodes, the boundary untouched.

A node is regular when it has its ideal number of edges: 4 inside the domain; on the boundary
``round(theta / 90 deg) + 1`` for the angle ``theta`` its quads fill there (3 on a straight
side, 2 at a right-angled corner), never less than 2. Where fronts meet, the mesher leaves many
3- and 5-edged nodes (the singularity metric counts the inside ones). Three local operations
remove many of them:

* **collapse** — a quad ``a b c d`` with ``a`` and ``c`` inside the domain is removed and ``a``
  and ``c`` become one node (two 3-edged nodes make one 4-edged node; ``b`` and ``d`` lose an
  edge each, which suits them when they have 5);
* **rotate** — the edge two quads share is turned to one of the two other long diagonals of
  their hexagon (its two ends lose an edge each, the two new ends gain one);
* **doublet** — an inside node with only two quads is removed and the two quads merged.

The cost of a node that is ``d`` edges off its ideal is ``d**2 + (d > 0)``: squared, so a
6-edged node (cost 5) is worse than two 5-edged ones and the operations do not trade many small
defects for one large one (which spoils the angles), plus one per irregular node, so their
count, what the singularity metric reads, falls with the total. An operation is applied only
where it lowers the cost of the nodes it touches, and where every quad it changes is strictly
convex with each corner's sine above ``min_sine`` and the worst of them at most
``QUALITY_SLACK`` worse (eq. 14) than the worst of the quads it replaces — at the positions it
leaves or after a few Laplacian steps of its own inside nodes. Where no single operation helps,
a rotation that keeps the cost is tried if a cost-lowering operation follows next to it (up to
``lookahead`` such moves in a row): that walks an irregular node towards one it can cancel
with. Boundary nodes never move and boundary edges never change, so the domain is kept
exactly. The operations run to a fixed point in a deterministic order (node and quad ids
ascending), each pass after the first only near what the last one changed; the cost falls with
every step, so it ends. Then the mesh is smoothed with the boundary fixed
(:mod:`freemesh.extraction.smoothing`, which never makes a quad invalid).

The search runs compiled (numba): :mod:`freemesh.extraction.cleanup_kernels` holds the mesh as
arrays (quad table, sorted node-to-quad incidence, edge counts) and the candidates,
:mod:`freemesh.extraction.cleanup_search` the placement, the undo, the lookahead and the passes;
this module prepares the arrays and reads the result. It is the Python version it replaced step
for step — the same candidates in the same order, the same arithmetic — and gives the same
meshes to the last bit (measured on D1-D10), about 40 times faster; the work grows linearly with
the mesh (``benchmarks/cleanup_speed.py``).

Measured on the paper's D1-D10 meshed by the shipped policy: singularity 101.0 -> 49.3 on
average, every shape metric better (element quality 0.904 -> 0.915, scaled Jacobian 0.944 ->
0.960, taper 0.125 -> 0.103), for 2-15 ms a domain with its smoothing, about 12 microseconds a
quad (``benchmarks/cleanup_speed.py``; the Python version took 0.1-0.7 s, 500 microseconds a
quad). The first call in a fresh environment compiles the kernels (about half a minute, once).

Quads are ``(Q, 4)`` node ids, counter-clockwise (conventions of :mod:`freemesh.geom.planar`).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace

import numpy as np

from freemesh.extraction import cleanup_kernels as K
from freemesh.extraction import cleanup_search
from freemesh.extraction.smoothing import smooth
from freemesh.geom.mesh import Mesh, boundary_node_mask, node_valence
from freemesh.geom.planar import corner_angles


@dataclass
class CleanupStats:
    collapses: int = 0
    rotations: int = 0
    doublets: int = 0
    passes: int = 0
    cost_before: int = 0
    cost_after: int = 0


def ideal_valence(nodes: np.ndarray, quads: np.ndarray, on_boundary: np.ndarray) -> np.ndarray:
    """4 inside; on the boundary ``max(2, round(theta / 90) + 1)`` for ``theta`` (degrees) the sum
    of the quad corners at the node. Halves round up, with a margin far above the sum's rounding
    noise, so a 135-degree corner reads 3 however its quads divide it."""
    theta = np.bincount(
        quads.ravel(), weights=corner_angles(nodes[quads]).ravel(), minlength=len(nodes)
    )
    steps = np.floor(theta[on_boundary] / 90.0 + 0.5 + 1e-7).astype(np.int64)
    ideal = np.full(len(nodes), 4, dtype=np.int64)
    ideal[on_boundary] = np.maximum(2, steps + 1)
    return ideal


def node_costs(valence: np.ndarray, ideal: np.ndarray) -> np.ndarray:
    """``d**2 + (d > 0)`` for ``d = |valence - ideal|``, per node."""
    d = np.abs(np.asarray(valence) - np.asarray(ideal))
    return d * d + (d > 0)


def valence_cost(mesh: Mesh) -> int:
    """The clean-up's objective over the whole mesh (nodes in no quad count nothing)."""
    n = len(mesh.nodes)
    valence = node_valence(n, mesh.quads)
    ideal = ideal_valence(mesh.nodes, mesh.quads, boundary_node_mask(n, mesh.quads))
    used = np.zeros(n, dtype=bool)
    used[mesh.quads.ravel()] = True
    return int(node_costs(valence, ideal)[used].sum())


#: Laplacian steps tried on an operation's own nodes before it is given up as invalid.
RELAX_STEPS = 4
#: After the first pass, only nodes this many edges from a change are searched again.
RINGS = 4
#: How much worse (eq. 14) an operation may make the worst quad it changes: the cost alone
#: would shear quads where the boundary's spacing changes (coarse to fine).
QUALITY_SLACK = 0.1


def _initial_sizes(n_quads: int, n_nodes: int, most: int) -> tuple[int, int, int, int]:
    """The search's tables: rows of the quad table kept free (it is compacted, between two nodes,
    when fewer are), its rows, quads round a node (``most`` at the start), touched-node entries
    per pass. A table that runs out is doubled and the search run again from the start (it is
    deterministic: the result is the same); these sizes never run out on the paper's domains."""
    reserve = n_quads + 4096
    return reserve, 2 * n_quads + 2 * reserve, max(16, 2 * most), 16 * n_nodes + 1024


def _boundary_and_valence(n: int, quads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`boundary_node_mask` and :func:`node_valence` of the quads, from one sort of the
    edges by a 1-D key (the 2-D ``np.unique`` of :func:`mesh_edges` costs more than the search
    on a small mesh)."""
    sides = np.sort(np.stack([quads.ravel(), np.roll(quads, -1, axis=1).ravel()], axis=1), 1)
    sides = sides[sides[:, 0] != sides[:, 1]]
    key, count = np.unique(sides[:, 0] * n + sides[:, 1], return_counts=True)
    a, b = key // n, key % n
    boundary = np.zeros(n, dtype=bool)
    boundary[a[count == 1]] = True
    boundary[b[count == 1]] = True
    return boundary, np.bincount(a, minlength=n) + np.bincount(b, minlength=n)


def _state(mesh: Mesh, quads: np.ndarray, boundary, ideal, valence, min_sine, sizes):
    """The arrays of a fresh :class:`~freemesh.extraction.cleanup_kernels.QuadState`, by field
    name, with ``sizes`` = (quad rows, quads per node, change entries); None when a node has
    more quads than that."""
    n = len(mesh.nodes)
    capacity, width, changes = max(sizes[0], len(quads) + 1), sizes[1], sizes[2]
    inc, ninc = cleanup_search.incidence(quads, n, width)
    if len(ninc) and ninc[0] < 0:
        return None
    arrays = {
        "x": np.array(mesh.nodes, dtype=np.float64),
        "quads": np.zeros((capacity, 4), dtype=np.int64),
        "alive": np.zeros(capacity, dtype=bool),
        "inc": inc,
        "ninc": ninc,
        "val": valence.astype(np.int64),
        "ideal": ideal.astype(np.int64),
        "boundary": boundary.copy(),
        "deleted": np.zeros(n, dtype=bool),
        "chg": np.zeros(changes, dtype=np.int64),
        "slot": np.full(n, -1, dtype=np.int64),
        "scratch": np.zeros((2, 2 * width + 2), dtype=np.int64),
        "counters": np.zeros(8, dtype=np.int64),
        "params": np.array([min_sine, QUALITY_SLACK], dtype=np.float64),
    }
    arrays["quads"][: len(quads)] = quads
    arrays["alive"][: len(quads)] = True
    arrays["counters"][K.NQ] = len(quads)
    return arrays


def clean_up(
    mesh: Mesh,
    min_sine: float = 0.2,
    max_passes: int = 20,
    smoothing: str = "laplacian",
    smoothing_iterations: int = 30,
    lookahead: int = 3,
    optimize_below: float = 0.0,
) -> Mesh:
    """The mesh after the operations and a smoothing; ``meta["cleanup"]`` counts them, with the
    cost (:func:`valence_cost`) before and after and the seconds taken.

    Only all-quad meshes are changed; a mesh with triangles is returned as it is. Nodes no quad
    uses any more are dropped; the others keep their order.
    """
    if len(mesh.triangles) or len(mesh.quads) == 0:
        return mesh
    t0 = time.perf_counter()
    n = len(mesh.nodes)
    quads = np.ascontiguousarray(mesh.quads, dtype=np.int64)
    boundary, valence = _boundary_and_valence(n, quads)
    ideal = ideal_valence(mesh.nodes, quads, boundary)
    used = np.zeros(n, dtype=bool)
    used[quads.ravel()] = True
    stats = CleanupStats(cost_before=int(node_costs(valence, ideal)[used].sum()))
    most = int(np.bincount(quads.ravel(), minlength=n).max())
    reserve, *sizes = _initial_sizes(len(quads), n, most)
    while True:
        st = _state(mesh, quads, boundary, ideal, valence, min_sine, sizes)
        if st is None:
            sizes[1] *= 2
            continue
        # The search changes the arrays of st in place.
        fields = [st[f] for f in K.FIELDS]
        cleanup_search.run(*fields, max_passes, lookahead, RINGS, RELAX_STEPS, reserve)
        status = int(st["counters"][K.STATUS])
        if status == K.OK:
            break
        grow = {K.FULL_QUADS: 0, K.FULL_INCIDENCE: 1, K.FULL_CHANGES: 2}[status]
        sizes[grow] *= 2
        if status == K.FULL_QUADS:
            reserve *= 2
    c = st["counters"]
    stats.collapses, stats.rotations, stats.doublets = map(
        int, (c[K.COLLAPSES], c[K.ROTATIONS], c[K.DOUBLETS])
    )
    stats.passes = int(c[K.PASSES])
    live = (st["ninc"] > 0) & ~st["deleted"]
    stats.cost_after = int(node_costs(st["val"], ideal)[live].sum())
    nq = int(c[K.NQ])
    quads = st["quads"][:nq][st["alive"][:nq]]
    keep = np.zeros(n, dtype=bool)
    keep[quads.ravel()] = True
    renumber = np.cumsum(keep) - 1
    nodes = st["x"][keep]
    quads = renumber[quads]
    fixed = boundary[keep]
    nodes = smooth(
        nodes, quads, fixed, smoothing, smoothing_iterations, optimize_below=optimize_below
    )
    meta = {**asdict(stats), "seconds": time.perf_counter() - t0}
    return replace(mesh, nodes=nodes, quads=quads, meta={**mesh.meta, "cleanup": meta})
