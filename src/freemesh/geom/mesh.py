"""Immutable meshes: node and element arrays.

Nodes are ``(N, 2)`` float64 in y-up axes; ``quads`` ``(Q, 4)`` and ``triangles`` ``(T, 3)`` are
0-based int64 node indices, every element counter-clockwise. ``meta`` carries the method, domain
name, seed, warnings and meshing ``seconds`` (CONTRACTS.md). A mesh of several regions has
``quad_region`` (one index per quad into ``meta["regions"]``, the region names). Transforms
return a new mesh.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from freemesh.geom.planar import polygon_areas


@dataclass(frozen=True)
class Mesh:
    nodes: np.ndarray
    quads: np.ndarray
    triangles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    meta: dict[str, Any] = field(default_factory=dict)
    quad_region: np.ndarray | None = None

    def __post_init__(self) -> None:
        nodes = np.asarray(self.nodes, dtype=np.float64).reshape(-1, 2)
        quads = np.asarray(self.quads, dtype=np.int64).reshape(-1, 4)
        tris = np.asarray(self.triangles, dtype=np.int64).reshape(-1, 3)
        for arr in (nodes, quads, tris):
            arr.setflags(write=False)
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "quads", quads)
        object.__setattr__(self, "triangles", tris)
        object.__setattr__(self, "meta", dict(self.meta))
        if self.quad_region is not None:
            region = np.asarray(self.quad_region, dtype=np.int64).reshape(-1)
            if len(region) != len(quads):
                raise ValueError(f"{len(region)} quad regions for {len(quads)} quads")
            region.setflags(write=False)
            object.__setattr__(self, "quad_region", region)

    @property
    def n_elements(self) -> int:
        return len(self.quads) + len(self.triangles)

    def quad_points(self) -> np.ndarray:
        """Corner coordinates of every quad, ``(Q, 4, 2)``."""
        return self.nodes[self.quads]

    def triangle_points(self) -> np.ndarray:
        return self.nodes[self.triangles]

    def with_meta(self, **meta: Any) -> Mesh:
        return replace(self, meta={**self.meta, **meta})

    def oriented(self) -> Mesh:
        """The same mesh with every element reordered counter-clockwise."""
        quads = np.array(self.quads)
        tris = np.array(self.triangles)
        if len(quads):
            flip = polygon_areas(self.nodes[quads]) < 0
            quads[flip] = quads[flip][:, ::-1]
        if len(tris):
            flip = polygon_areas(self.nodes[tris]) < 0
            tris[flip] = tris[flip][:, ::-1]
        return replace(self, quads=quads, triangles=tris)

    def area(self) -> float:
        total = 0.0
        if len(self.quads):
            total += float(polygon_areas(self.quad_points()).sum())
        if len(self.triangles):
            total += float(polygon_areas(self.triangle_points()).sum())
        return total


# ---------------------------------------------------------------------------------------------
# Topology: the one place that finds a mesh's edges, boundary and valences.


def mesh_edges(*element_arrays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edges ``(E, 2)`` (smaller node first, sorted) of element arrays ``(k, n)``
    (quads, triangles, or both), and how many element sides use each edge.

    A repeated node in a collapsed element is not an edge.
    """
    sides = [
        np.stack([e.reshape(-1), np.roll(e, -1, axis=1).reshape(-1)], axis=1)
        for e in element_arrays
        if len(e)
    ]
    if not sides:
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)
    pairs = np.sort(np.concatenate(sides), axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    edges, counts = np.unique(pairs, axis=0, return_counts=True)
    return edges.astype(np.int64), counts


def boundary_node_mask(n_nodes: int, *element_arrays: np.ndarray) -> np.ndarray:
    """Which nodes lie on an edge that exactly one element side uses."""
    edges, counts = mesh_edges(*element_arrays)
    mask = np.zeros(n_nodes, dtype=bool)
    mask[edges[counts == 1].reshape(-1)] = True
    return mask


def node_valence(n_nodes: int, *element_arrays: np.ndarray) -> np.ndarray:
    """The number of distinct edges at every node (0 for a node no element uses)."""
    edges, _ = mesh_edges(*element_arrays)
    return np.bincount(edges.reshape(-1), minlength=n_nodes)


def joined_nodes(
    meshes: list[Mesh], grid: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The nodes of ``meshes`` made one where their coordinates are equal (bitwise, or on the
    same point of a grid of spacing ``grid``), in order of first appearance: the joined nodes,
    each old node's new index (old nodes numbered mesh after mesh) and each mesh's offset."""
    every = np.concatenate([m.nodes for m in meshes])
    keys = every if grid is None else np.round(every / grid).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    # Renumber in order of first appearance so the first mesh's nodes keep their indices.
    keep = np.sort(first)
    new_index = np.empty(len(every), dtype=np.int64)
    new_index[keep] = np.arange(len(keep))
    index = new_index[first[inverse.reshape(-1)]]
    offsets = np.cumsum([0] + [len(m.nodes) for m in meshes])
    return every[keep], index, offsets
