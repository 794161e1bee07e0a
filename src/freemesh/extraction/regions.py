"""Meshing a :class:`~freemesh.geom.regions.RegionSet`: the policy meshes every part on its own
(:func:`freemesh.extraction.attempts.mesh_until_done`, clean-up included), and the parts' meshes
are joined where their boundary points are the same (bitwise: the region set made them so).

The parts' boundary nodes never move (the mesher keeps every boundary point as a node, and the
clean-up and smoothing keep the boundary), so the joined mesh is conforming: an interface edge
is a side of exactly one quad on each side. That is checked, not assumed: a mesh whose joined
boundary is not the region set's outer boundary is a :class:`~freemesh.errors.MeshingError`.
"""

from __future__ import annotations

import time

import numpy as np

from freemesh.errors import MeshingError, printable
from freemesh.extraction.attempts import mesh_until_done
from freemesh.extraction.mesher import MesherConfig
from freemesh.extraction.policy import Policy
from freemesh.geom.discretise import check_spacing
from freemesh.geom.domain import Domain
from freemesh.geom.mesh import Mesh, joined_nodes, mesh_edges
from freemesh.geom.regions import RegionSet, halved

#: How many times a geometry that no rung meshes gets its boundary segments halved.
HALVINGS = 2


def mesh_geometry(
    geometry: Domain | RegionSet,
    policy: Policy,
    config: MesherConfig | None = None,
    seed: int = 0,
) -> Mesh:
    """A domain meshed by :func:`mesh_until_done`, a region set by :func:`mesh_regions`.

    When no rung of the ladder finishes, the boundary is too coarse for the policy where it
    is narrow (a target size larger than a wedge or a neck is wide): every boundary segment is
    halved (:func:`freemesh.geom.regions.halved`, all points kept) and meshing tried again, up
    to :data:`HALVINGS` times, with a warning in ``meta``. A boundary whose own spacing implies
    more than 10^6 elements is refused first (:func:`freemesh.geom.discretise.check_spacing`).
    """
    t0 = time.perf_counter()
    parts = geometry.parts if isinstance(geometry, RegionSet) else (geometry,)
    check_spacing(
        f"'{printable(geometry.name)}'",
        geometry.area,
        np.concatenate([p.segment_lengths() for p in parts]),
    )
    reasons = []
    for k in range(HALVINGS + 1):
        try:
            if isinstance(geometry, RegionSet):
                mesh = mesh_regions(geometry, policy, config, seed)
            else:
                mesh = mesh_until_done(geometry, policy, config, seed=seed)
        except MeshingError as exc:
            reasons.append(str(exc))
            if k == HALVINGS:
                raise MeshingError(
                    f"{reasons[0]} (and with every boundary segment halved, {HALVINGS} times: "
                    f"{exc})",
                    partial=exc.partial,
                ) from None
            geometry = halved(geometry)
            continue
        if k == 0:
            return mesh
        note = (
            f"meshed with every boundary segment split into {2**k} (the boundary as given "
            f"left no finished mesh: {' '.join(reasons[0].split())[:120]})"
        )
        return mesh.with_meta(
            warnings=[*mesh.meta.get("warnings", []), note],
            seconds=time.perf_counter() - t0,
            boundary_halved=k,
        )
    raise AssertionError("unreachable")


def mesh_regions(
    regions: RegionSet, policy: Policy, config: MesherConfig | None = None, seed: int = 0
) -> Mesh:
    """One conforming mesh of every part, ``quad_region`` naming each quad's region."""
    t0 = time.perf_counter()
    meshes = []
    for k, part in enumerate(regions.parts):
        try:
            meshes.append(mesh_until_done(part, policy, config, seed=seed))
        except MeshingError as exc:
            raise MeshingError(
                f"region '{regions.names[regions.part_region[k]]}' (part {k + 1} of "
                f"{len(regions.parts)}): {exc}"
            ) from None
    nodes, quads = join_meshes(meshes)
    region = np.concatenate(
        [np.full(len(m.quads), regions.part_region[k]) for k, m in enumerate(meshes)]
    )
    edges, uses = mesh_edges(quads)
    outer = sum(p.n_boundary_edges for p in regions.parts) - 2 * _interface_edges(regions)
    if int((uses == 1).sum()) != outer or (uses > 2).any():
        raise MeshingError(
            "the regions' meshes do not join: their interfaces are not conforming "
            f"({int((uses == 1).sum())} boundary edges where {outer} were expected)"
        )
    warnings = [w for m in meshes for w in m.meta.get("warnings", [])]
    meta = {
        **meshes[0].meta,
        "domain": regions.name,
        "warnings": [*regions.warnings, *warnings],
        "regions": list(regions.names),
        "parts": [
            {
                "region": regions.names[regions.part_region[k]],
                "quads": len(m.quads),
                "attempt": m.meta.get("attempt"),
                "seconds": m.meta.get("seconds"),
            }
            for k, m in enumerate(meshes)
        ],
        "seconds": time.perf_counter() - t0,
    }
    return Mesh(nodes=nodes, quads=quads, meta=meta, quad_region=region)


def join_meshes(meshes: list[Mesh]) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and quads of ``meshes`` side by side, nodes at bitwise-equal coordinates made one
    (the first mesh's index kept)."""
    nodes, index, offsets = joined_nodes(meshes)
    quads = np.concatenate([index[m.quads + offsets[k]] for k, m in enumerate(meshes)])
    return nodes, quads


def _interface_edges(regions: RegionSet) -> int:
    """Boundary edges that two parts share (each counted once)."""
    pairs = [
        np.concatenate([ring, np.roll(ring, -1, axis=0)], axis=1)
        for part in regions.parts
        for ring in part.rings
    ]
    _, counts = np.unique(_edge_keys(np.concatenate(pairs)), axis=0, return_counts=True)
    return int((counts == 2).sum())


def _edge_keys(pairs: np.ndarray) -> np.ndarray:
    """Rows ``(x0, y0, x1, y1)`` with the end points ordered by (x, y): one key per edge."""
    a, b = pairs[:, :2], pairs[:, 2:]
    swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    lo = np.where(swap[:, None], b, a)
    hi = np.where(swap[:, None], a, b)
    return np.concatenate([lo, hi], axis=1)
