"""Gmsh quad-dominant baselines that keep the domain's boundary vertices (paper Tables 9-12).

Both methods triangulate and then recombine triangles into quads with Blossom
(``Mesh.RecombinationAlgorithm=1``); they differ in the triangulator:

* ``"blossom"`` (GB): Delaunay, ``Mesh.Algorithm=5``;
* ``"delquad"`` (GD): Frontal-Delaunay for quads, ``Mesh.Algorithm=8``;
* ``"fullquad"`` (GF): DelQuad made all-quad by Gmsh's subdivision (``Mesh.SubdivisionAlgorithm
  =1``: every quad into four, every triangle into three). Every boundary segment gets its
  midpoint — on the polygon, so the domain is exactly the same — and the boundary points stay
  nodes; the elements have half the boundary's size. It is the all-quad rival of the FE check
  (:mod:`freemesh.assess.fe_accuracy`), beside FreeMesh on the boundary split in two (the same
  boundary nodes, :func:`freemesh.geom.generate.refine`): DelQuad leaves triangles on some
  domains. (Gmsh's full-quad recombination, ``Mesh.RecombinationAlgorithm=2/3``, would mesh at
  twice the size first, but needs every curve's 1D mesh divisible by two: a boundary kept
  point for point has one element per curve.)

The boundary is kept exactly as given — in the input's direction and starting point, and with an
odd edge count left odd (load the domain with ``odd_boundary="keep"``), since Gmsh needs no
parity and may leave a triangle: every boundary point is a Gmsh point whose mesh size is the mean of
its two adjacent segment lengths, and every boundary segment is a line made transfinite with two
nodes, so Gmsh adds no node on it (but the midpoints of ``"fullquad"``). The result of the first
two is quad-dominant: triangles Blossom could not pair stay in ``Mesh.triangles``.

In the returned :class:`~freemesh.geom.mesh.Mesh` the first ``len(domain.boundary_points)``
nodes are the domain's boundary points, bit for bit and in ``domain.boundary_points`` order
(outer ring, then each hole); interior nodes follow in Gmsh's node order. Elements are
counter-clockwise.

Gmsh is a process-wide singleton: calls are serialised by a lock, and each call initialises and
finalises Gmsh, so do not use this while other code in the process holds a Gmsh session.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np

from freemesh.errors import BaselineError, one_line
from freemesh.geom.domain import Domain
from freemesh.geom.mesh import Mesh, joined_nodes
from freemesh.geom.regions import RegionSet
from freemesh.io.domain_files import load_domain
from freemesh.io.gmsh_lock import GMSH_LOCK
from freemesh.io.project_domains import BASELINE_DOMAINS

Method = Literal["blossom", "delquad", "fullquad"]

#: ``Mesh.Algorithm`` for each method.
GMSH_ALGORITHM: dict[str, int] = {"blossom": 5, "delquad": 8, "fullquad": 8}
#: Methods subdivided to all quads (every boundary segment split in two).
_SUBDIVIDED = {"fullquad"}

_GMSH_LOCK = GMSH_LOCK

#: Gmsh element type codes (first-order elements).
_GMSH_TRIANGLE = 2
_GMSH_QUAD = 3


@dataclass(frozen=True)
class BaselinesConfig:
    """The ``baselines`` stage: which methods on which of the project's domains."""

    methods: tuple[Method, ...] = ("blossom", "delquad")
    domains: tuple[str, ...] = BASELINE_DOMAINS
    seed: int = 0  #: Gmsh's Mesh.RandomSeed (recorded; one thread makes it irrelevant)


def load_as_given(path) -> Domain:
    """Load a domain the way the baselines take it: exactly as given.

    Only exact repeats are dropped and an odd boundary stays odd — Gmsh needs neither fix, and
    adding or removing a point would change the boundary being compared. This is also how the
    reference Gmsh figures in ``shared/benchmarks/README.md`` were produced.
    """
    return load_domain(path, odd_boundary="keep", duplicate_tolerance=0.0)


def gmsh_quad_mesh(domain: Domain, method: Method, seed: int = 0) -> Mesh:
    """Mesh ``domain`` with Gmsh's Blossom (``"blossom"``), DelQuad (``"delquad"``) or
    subdivided all-quad DelQuad (``"fullquad"``) pipeline (module docstring).

    Deterministic for a given domain, method and seed (one thread, fixed ``Mesh.RandomSeed``).
    ``meta`` holds method (``"gmsh-blossom"`` / ``"gmsh-delquad"``), domain, seed, warnings,
    ``seconds`` (wall time of Gmsh's meshing call only) and ``gmsh_version``.
    Raises :class:`BaselineError` when Gmsh fails or does not keep the boundary.
    """
    if method not in GMSH_ALGORITHM:
        raise ValueError(f"method must be one of {sorted(GMSH_ALGORITHM)}, not {method!r}")
    import gmsh  # deferred: loading libgmsh takes a while and most users never need it

    with _GMSH_LOCK:
        # interruptible=False: Gmsh would otherwise install a SIGINT handler, which Python only
        # allows on the main thread.
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            version = gmsh.option.getString("General.Version")
            nodes, quads, tris, seconds = _mesh_with_gmsh(gmsh, domain, method, seed)
        except BaselineError:
            raise
        except Exception as exc:  # the Gmsh API raises plain Exception with its last error
            raise BaselineError(
                f"gmsh {method} failed on domain '{domain.name}': {one_line(exc)}"
            ) from None
        finally:
            gmsh.finalize()

    mesh = Mesh(
        nodes=nodes,
        quads=quads,
        triangles=tris,
        meta={
            "method": f"gmsh-{method}",
            "domain": domain.name,
            "seed": seed,
            "warnings": list(domain.warnings),
            "seconds": seconds,
            "gmsh_version": version,
        },
    )
    return mesh.oriented()


def gmsh_geometry_mesh(geometry: Domain | RegionSet, method: Method, seed: int = 0) -> Mesh:
    """:func:`gmsh_quad_mesh` of a domain, or of every part of a region set, the parts' meshes
    joined where their nodes coincide (they share their boundary points, so the mesh is
    conforming; the midpoints ``"fullquad"`` adds on a shared segment are joined within
    rounding of the domain's extent). ``quad_region`` and ``meta["regions"]`` name each quad's
    region, as FreeMesh's own region meshes do."""
    if isinstance(geometry, Domain):
        return gmsh_quad_mesh(geometry, method, seed)
    meshes = [gmsh_quad_mesh(part, method, seed) for part in geometry.parts]
    extent = float(np.ptp(np.concatenate([m.nodes for m in meshes]), axis=0).max())
    # One key per node, on a grid far finer than any element and far coarser than rounding.
    nodes, index, offsets = joined_nodes(meshes, grid=1e-9 * extent)
    quads = np.concatenate([index[m.quads + offsets[k]] for k, m in enumerate(meshes)])
    tris = np.concatenate(
        [index[m.triangles.reshape(-1, 3) + offsets[k]] for k, m in enumerate(meshes)]
    )
    region = np.concatenate(
        [np.full(len(m.quads), geometry.part_region[k]) for k, m in enumerate(meshes)]
    )
    meta = {
        **meshes[0].meta,
        "domain": geometry.name,
        "warnings": [*geometry.warnings, *(w for m in meshes for w in m.meta["warnings"])],
        "seconds": sum(m.meta["seconds"] for m in meshes),
        "regions": list(geometry.names),
    }
    return Mesh(
        nodes=nodes, quads=quads, triangles=tris, meta=meta, quad_region=region
    ).oriented()


def _mesh_with_gmsh(
    gmsh, domain: Domain, method: str, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    gmsh.model.add(domain.name or "domain")
    geo = gmsh.model.geo
    boundary = domain.boundary_points
    point_tags: list[int] = []
    loops: list[int] = []
    # Gmsh's frontal meshers depend on where each curve loop starts and which way it runs, so
    # the loops are built as the input gave them (what a user running Gmsh on the file gets).
    flags = domain.reversed_input or (False,) * len(domain.rings)
    for ring, flipped in zip(domain.rings_as_given(), flags, strict=True):
        n = len(ring)
        seg = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1)
        # Point i sits between segment i-1 (to its left in ring order) and segment i.
        size = 0.5 * (seg + np.roll(seg, 1))
        tags = [
            geo.addPoint(float(x), float(y), 0.0, float(h))
            for (x, y), h in zip(ring, size, strict=True)
        ]
        lines = [geo.addLine(tags[i], tags[(i + 1) % n]) for i in range(n)]
        for line in lines:
            # Two nodes per segment: its end points, so Gmsh adds no boundary node.
            geo.mesh.setTransfiniteCurve(line, 2)
        loops.append(geo.addCurveLoop(lines))
        point_tags.extend(tags[::-1] if flipped else tags)  # back to domain order
    geo.addPlaneSurface(loops)
    geo.synchronize()

    opt = gmsh.option.setNumber
    opt("General.NumThreads", 1)
    opt("Mesh.Algorithm", GMSH_ALGORITHM[method])
    opt("Mesh.RecombineAll", 1)
    opt("Mesh.RecombinationAlgorithm", 1)
    if method in _SUBDIVIDED:
        opt("Mesh.SubdivisionAlgorithm", 1)
    # Recorded for completeness: with one thread, Gmsh 4.15.2's 2D algorithms 5 and 8 gave
    # identical meshes for seeds 0, 1, 2, 3 and 42 on the paper domains.
    opt("Mesh.RandomSeed", seed)

    t0 = time.perf_counter()
    gmsh.model.mesh.generate(2)
    seconds = time.perf_counter() - t0

    # Map every boundary point to the node Gmsh placed on its point entity.
    node_tags, coords, _ = gmsh.model.mesh.getNodes()
    node_tags = np.asarray(node_tags, dtype=np.int64)
    xy = np.asarray(coords, dtype=np.float64).reshape(-1, 3)[:, :2]
    boundary_tags = np.empty(len(point_tags), dtype=np.int64)
    for k, ptag in enumerate(point_tags):
        tags_k, _, _ = gmsh.model.mesh.getNodes(0, ptag)
        if len(tags_k) != 1:
            raise BaselineError(
                f"gmsh {method} on '{domain.name}': boundary point {k} has {len(tags_k)} nodes"
            )
        boundary_tags[k] = tags_k[0]
    on_curves, _, _ = gmsh.model.mesh.getNodes(1, -1)
    if len(on_curves) and method not in _SUBDIVIDED:
        raise BaselineError(
            f"gmsh {method} on '{domain.name}' added {len(on_curves)} node(s) on the boundary"
        )

    types, _, elem_nodes = gmsh.model.mesh.getElements(2, -1)
    conn = {int(t): np.asarray(e, dtype=np.int64) for t, e in zip(types, elem_nodes, strict=True)}
    other = sorted(set(conn) - {_GMSH_TRIANGLE, _GMSH_QUAD})
    if other:
        raise BaselineError(
            f"gmsh {method} on '{domain.name}' produced element types {other} "
            "besides quads and triangles"
        )
    quad_tags = conn.get(_GMSH_QUAD, np.zeros(0, dtype=np.int64)).reshape(-1, 4)
    tri_tags = conn.get(_GMSH_TRIANGLE, np.zeros(0, dtype=np.int64)).reshape(-1, 3)
    if len(quad_tags) + len(tri_tags) == 0:
        raise BaselineError(f"gmsh {method} produced no elements on '{domain.name}'")

    # Renumber: boundary points first in domain order, then the interior nodes that elements
    # use, in Gmsh's (deterministic) node-tag order.
    used = np.unique(np.concatenate([quad_tags.ravel(), tri_tags.ravel()]))
    interior_tags = np.setdiff1d(used, boundary_tags)  # sorted
    order = np.concatenate([boundary_tags, interior_tags])
    position = np.full(int(node_tags.max()) + 1, -1, dtype=np.int64)
    position[node_tags] = np.arange(len(node_tags))
    if (position[order] < 0).any():
        raise BaselineError(f"gmsh {method} on '{domain.name}': elements refer to unknown nodes")
    nodes = xy[position[order]]
    if not np.array_equal(nodes[: len(boundary)], boundary):
        k = int(np.argmax((nodes[: len(boundary)] != boundary).any(axis=1)))
        raise BaselineError(
            f"gmsh {method} on '{domain.name}' moved boundary point {k} "
            f"({boundary[k, 0]!r}, {boundary[k, 1]!r})"
        )
    new_index = np.full(int(order.max()) + 1, -1, dtype=np.int64)
    new_index[order] = np.arange(len(order))
    return nodes, new_index[quad_tags], new_index[tri_tags], seconds
