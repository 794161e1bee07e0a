"""CAD parts (STEP, IGES, BREP, .geo) read by Gmsh's OCC kernel, their boundary discretised by
Gmsh's own 1D meshing at a target size, so every boundary node lies on the exact curve.

The part must have one planar face in a plane ``z = const`` (a face of several loops: an outer
contour and holes). Each of its curves gets ``round(length / size)`` segments (at least three
on a closed curve, a full circle), one more on the best-suited curve when the total is odd
(:func:`freemesh.geom.discretise.segment_counts`); the curves are made transfinite with those
counts and meshed in 1D; the line elements are chained into closed rings, which
:func:`freemesh.geom.domain.parse_domain` orients (outer counter-clockwise, holes clockwise).
Every failure is a one-line :class:`~freemesh.errors.DomainError`.

Gmsh is a process-wide singleton: this holds :data:`freemesh.io.gmsh_lock.GMSH_LOCK` while it
runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freemesh.errors import DomainError, one_line
from freemesh.geom import planar
from freemesh.geom.discretise import MAX_ELEMENTS, expected_elements, segment_counts
from freemesh.geom.domain import Domain, parse_domain
from freemesh.io.gmsh_lock import GMSH_LOCK

#: Extensions read through Gmsh's OCC kernel.
CAD_EXTENSIONS = (".step", ".stp", ".iges", ".igs", ".brep", ".geo")


def load_cad(path: str | Path, size: float) -> Domain:
    """The planar face of a CAD file as a :class:`Domain` with boundary nodes about ``size``
    apart (module docstring)."""
    p = Path(path)
    if not p.is_file():
        raise DomainError(f"cannot read '{p}': no such file")
    import gmsh

    with GMSH_LOCK:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            rings = _face_rings(gmsh, p, size)
        except DomainError:
            raise
        except Exception as exc:  # Gmsh raises plain Exception with its last error
            raise DomainError(f"cannot read CAD file '{p}': {one_line(exc)}") from None
        finally:
            gmsh.finalize()
    outer = max(range(len(rings)), key=lambda k: abs(planar.signed_area(rings[k])))
    holes = [r.tolist() for k, r in enumerate(rings) if k != outer]
    return parse_domain(
        {"name": p.stem, "outer": rings[outer].tolist(), "holes": holes}, odd_boundary="error"
    )


def _face_rings(gmsh, p: Path, size: float) -> list[np.ndarray]:
    if p.suffix.lower() == ".geo":
        gmsh.open(str(p))
    else:
        gmsh.model.occ.importShapes(str(p))
        gmsh.model.occ.synchronize()
    faces = gmsh.model.getEntities(2)
    if not faces:
        raise DomainError(f"CAD file '{p}' has no face to mesh")
    if len(faces) > 1:
        raise DomainError(
            f"CAD file '{p}' has {len(faces)} faces; one planar face is supported so far"
        )
    tag = faces[0][1]
    kind = gmsh.model.getType(2, tag)
    if kind not in ("Plane", "Plane surface"):
        raise DomainError(f"the face of CAD file '{p}' is not planar (a {kind} surface)")
    area = gmsh.model.occ.getMass(2, tag) if p.suffix.lower() != ".geo" else 0.0
    if expected_elements(area, size) > MAX_ELEMENTS:
        raise DomainError(
            f"--size {size:g} asks for about {expected_elements(area, size):.3g} elements on "
            f"'{p.name}' (area {area:g}); more than {MAX_ELEMENTS:,} is refused"
        )
    curves = sorted({abs(c) for _, c in gmsh.model.getBoundary([(2, tag)], oriented=False)})
    lengths = np.array([gmsh.model.occ.getMass(1, c) if p.suffix.lower() != ".geo"
                        else _curve_length(gmsh, c) for c in curves])  # fmt: skip
    closed = np.array([_is_closed(gmsh, c) for c in curves])
    counts = segment_counts(lengths, size, np.where(closed, 3, 1))
    for c, n in zip(curves, counts, strict=True):
        gmsh.model.mesh.setTransfiniteCurve(c, int(n) + 1)
    gmsh.model.mesh.generate(1)
    _, coords, _ = gmsh.model.mesh.getNodes(1, -1, includeBoundary=True)
    xyz = np.asarray(coords).reshape(-1, 3)
    extent = float(np.ptp(xyz[:, :2], axis=0).max()) if len(xyz) else 0.0
    if len(xyz) and np.ptp(xyz[:, 2]) > 1e-9 * max(extent, 1e-300):
        raise DomainError(
            f"the face of CAD file '{p}' is not in a plane z = const (z from "
            f"{xyz[:, 2].min():g} to {xyz[:, 2].max():g}); rotate the part into the XY plane"
        )
    return _chain(gmsh, curves)


def _curve_length(gmsh, c: int) -> float:
    lo, hi = gmsh.model.getParametrizationBounds(1, c)
    t = np.linspace(lo[0], hi[0], 257)
    xyz = np.asarray(gmsh.model.getValue(1, c, t)).reshape(-1, 3)
    return float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum())


def _is_closed(gmsh, c: int) -> bool:
    ends = gmsh.model.getBoundary([(1, c)], oriented=False)
    return len({t for _, t in ends}) < 2


def _chain(gmsh, curves: list[int]) -> list[np.ndarray]:
    """The curves' line elements chained into closed rings of node coordinates."""
    neighbours: dict[int, list[int]] = {}
    xy: dict[int, np.ndarray] = {}
    for c in curves:
        tags, coords, _ = gmsh.model.mesh.getNodes(1, c, includeBoundary=True)
        for t, x in zip(tags, np.asarray(coords).reshape(-1, 3), strict=True):
            xy[int(t)] = x[:2]
        _, _, elems = gmsh.model.mesh.getElements(1, c)
        for a, b in np.asarray(elems[0], dtype=np.int64).reshape(-1, 2):
            neighbours.setdefault(int(a), []).append(int(b))
            neighbours.setdefault(int(b), []).append(int(a))
    if any(len(v) != 2 for v in neighbours.values()):
        raise DomainError("the face's boundary curves do not form closed loops")
    rings, seen = [], set()
    for start in neighbours:
        if start in seen:
            continue
        ring, prev, at = [start], None, start
        seen.add(start)
        while True:
            a, b = neighbours[at]
            nxt = b if a == prev else a
            if nxt == start:
                break
            ring.append(nxt)
            seen.add(nxt)
            prev, at = at, nxt
        rings.append(np.array([xy[t] for t in ring]))
    return rings

