"""CAD parts (STEP, IGES, BREP, .geo) read by Gmsh's OCC kernel, their boundary discretised by
Gmsh's own 1D meshing at a target size, so every boundary node lies on the exact curve.

The part's faces must be planar and lie in one plane (a face may have several loops: an outer
contour and holes); a plane other than ``z = const`` is meshed in its own orthonormal axes,
with a warning that names them. Several faces are regions of one mesh: OCC's boolean
fragment makes touching faces share their curves (overlapping faces are refused), and each face
is a region named by its CAD label (``face1``, ... when it has none). Each curve gets
``round(length / h)`` segments, ``h`` the size or on a curved curve the local size of its
largest curvature (:class:`freemesh.geom.discretise.Sizing`), at least three on a closed
curve, and one more on the fewest best-suited curves that make every face's total even
(:func:`freemesh.geom.regions.parity_increments`); the curves are made transfinite with those
counts and meshed in 1D, so a shared curve has one set of nodes; each face's line elements are
chained into closed rings, which :func:`freemesh.geom.domain.parse_domain` orients (outer
counter-clockwise, holes clockwise).
Every failure is a one-line :class:`~freemesh.errors.DomainError`.

Gmsh is a process-wide singleton: this holds :data:`freemesh.io.gmsh_lock.GMSH_LOCK` while it
runs.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from freemesh.errors import DomainError, one_line
from freemesh.geom import planar
from freemesh.geom.discretise import (
    MAX_ELEMENTS,
    Sizing,
    as_sizing,
    curve_counts,
    expected_elements,
    extra_segment_cost,
)
from freemesh.geom.domain import Domain, parse_domain
from freemesh.geom.regions import RegionSet, parity_increments
from freemesh.io.gmsh_lock import GMSH_LOCK

#: Extensions read through Gmsh's OCC kernel.
CAD_EXTENSIONS = (".step", ".stp", ".iges", ".igs", ".brep", ".geo")


def load_cad(path: str | Path, size: float | Sizing) -> Domain | RegionSet:
    """The planar faces of a CAD file with boundary nodes about ``size`` apart (module
    docstring): a :class:`Domain` for one face, a :class:`RegionSet` for several."""
    p = Path(path)
    if not p.is_file():
        raise DomainError(f"cannot read '{p}': no such file")
    import gmsh

    with GMSH_LOCK:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            faces, note = _face_rings(gmsh, p, as_sizing(size))
        except DomainError:
            raise
        except Exception as exc:  # Gmsh raises plain Exception with its last error
            raise DomainError(f"cannot read CAD file '{p}': {one_line(exc)}") from None
        finally:
            gmsh.finalize()
    domains = [_face_domain(name, rings) for name, rings in faces]
    notes = (note,) if note else ()
    if len(domains) == 1:
        return replace(domains[0], name=p.stem, warnings=domains[0].warnings + notes)
    return RegionSet(
        name=p.stem,
        names=tuple(d.name for d in domains),
        parts=tuple(domains),
        part_region=tuple(range(len(domains))),
        warnings=tuple(w for d in domains for w in d.warnings) + notes,
    )


def _face_domain(name: str, rings: list[np.ndarray]) -> Domain:
    outer = max(range(len(rings)), key=lambda k: abs(planar.signed_area(rings[k])))
    holes = [r.tolist() for k, r in enumerate(rings) if k != outer]
    try:
        return parse_domain(
            {"name": name, "outer": rings[outer].tolist(), "holes": holes},
            odd_boundary="error",
            duplicate_tolerance=0.0,
        )
    except DomainError as exc:
        raise DomainError(f"face '{name}': {exc}") from None


def _face_rings(
    gmsh, p: Path, sizing: Sizing
) -> tuple[list[tuple[str, list[np.ndarray]]], str | None]:
    """Every face's name and boundary rings, its curves meshed at about ``size`` with counts
    that make every face's boundary even; and a warning about the plane, if any."""
    occ = gmsh.model.occ
    if p.suffix.lower() == ".geo":
        gmsh.open(str(p))
    else:
        occ.importShapes(str(p))
        occ.synchronize()
    faces = gmsh.model.getEntities(2)
    if not faces:
        raise DomainError(f"CAD file '{p}' has no face to mesh")
    for _, tag in faces:
        kind = gmsh.model.getType(2, tag)
        if kind not in ("Plane", "Plane surface"):
            raise DomainError(f"face {tag} of CAD file '{p}' is not planar (a {kind} surface)")
    names = _face_names(gmsh, faces)
    if len(faces) > 1 and p.suffix.lower() != ".geo":
        faces = _fragmented(gmsh, p, faces)
    area = sum(occ.getMass(2, t) for _, t in faces) if p.suffix.lower() != ".geo" else 0.0
    size = sizing.straight
    if expected_elements(area, size) > MAX_ELEMENTS:
        raise DomainError(
            f"--size {size:g} asks for about {expected_elements(area, size):.3g} elements on "
            f"'{p.name}' (area {area:g}); more than {MAX_ELEMENTS:,} is refused"
        )
    bounds = [
        sorted({abs(c) for _, c in gmsh.model.getBoundary([f], oriented=False)}) for f in faces
    ]
    curves = sorted({c for b in bounds for c in b})
    owners = [tuple(k for k, b in enumerate(bounds) if c in b) for c in curves]
    lengths = np.array(
        [
            occ.getMass(1, c) if p.suffix.lower() != ".geo" else _curve_length(gmsh, c)
            for c in curves
        ]
    )
    closed = np.array([_is_closed(gmsh, c) for c in curves])
    curvature = np.array([_largest_curvature(gmsh, c) for c in curves])
    counts = curve_counts(lengths, curvature, sizing, np.where(closed, 3, 1))
    cost = extra_segment_cost(lengths, counts, sizing.local(curvature))
    counts = parity_increments(counts, owners, cost, len(faces))
    for c, n in zip(curves, counts, strict=True):
        gmsh.model.mesh.setTransfiniteCurve(c, int(n) + 1)
    gmsh.model.mesh.generate(1)
    _, coords, _ = gmsh.model.mesh.getNodes(1, -1, includeBoundary=True)
    to_plane, note = _plane_coordinates(np.asarray(coords).reshape(-1, 3), p)
    return [(names[k], _chain(gmsh, b, to_plane)) for k, b in enumerate(bounds)], note


def _plane_coordinates(xyz: np.ndarray, p: Path):
    """The map from 3D points to 2D coordinates in the faces' plane, and a warning when it is
    not ``z = const``: then the plane's own orthonormal axes (origin and axes in the warning).
    Faces in different planes are refused."""
    extent = float(np.ptp(xyz, axis=0).max()) if len(xyz) else 0.0
    tol = 1e-9 * max(extent, 1e-300)
    if not len(xyz) or np.ptp(xyz[:, 2]) <= tol:
        return (lambda x: x[..., :2]), None
    origin = xyz.mean(axis=0)
    _, _, axes = np.linalg.svd(xyz - origin, full_matrices=False)
    u, v, normal = axes
    if np.abs((xyz - origin) @ normal).max() > tol:
        raise DomainError(f"the faces of CAD file '{p}' are not in one plane")
    if np.cross(u, v) @ np.array([0.0, 0.0, 1.0]) < 0:  # keep y-up when looking down z
        v = -v
    fmt = lambda a: "(" + ", ".join(f"{c:.6g}" for c in a) + ")"  # noqa: E731
    note = (
        f"the part lies in a plane that is not z = const: meshed in the plane's own axes, "
        f"x along {fmt(u)}, y along {fmt(v)}, from {fmt(origin)}"
    )
    return (lambda x: np.stack([(x - origin) @ u, (x - origin) @ v], axis=-1)), note


def _face_names(gmsh, faces: list[tuple[int, int]]) -> list[str]:
    """A face's CAD label (the last part of Gmsh's entity name), unless it is missing, repeated
    or the STEP translator's own (``Open CASCADE STEP translator ...``): then ``face<k>``."""
    labels = [gmsh.model.getEntityName(2, t).split("/")[-1].strip() for _, t in faces]
    return [
        label
        if label and not label.startswith("Open CASCADE") and labels.count(label) == 1
        else f"face{k + 1}"
        for k, label in enumerate(labels)
    ]


def _fragmented(gmsh, p: Path, faces: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The faces made to share the curves where they touch (OCC's boolean fragment); faces
    that overlap are refused."""
    occ = gmsh.model.occ
    before = sum(occ.getMass(2, t) for _, t in faces)
    _, pieces = occ.fragment(faces[:1], faces[1:])
    occ.synchronize()
    if any(len(piece) != 1 for piece in pieces):
        raise DomainError(f"faces of CAD file '{p}' overlap; regions must only touch")
    out = [piece[0] for piece in pieces]  # in the order of ``faces``
    if abs(sum(occ.getMass(2, t) for _, t in out) - before) > 1e-9 * before:
        raise DomainError(f"faces of CAD file '{p}' overlap; regions must only touch")
    return out


def _largest_curvature(gmsh, c: int) -> float:
    """The largest curvature along curve ``c`` (sampled at 33 parameters; 0 on a line)."""
    lo, hi = gmsh.model.getParametrizationBounds(1, c)
    k = gmsh.model.getCurvature(1, c, np.linspace(lo[0], hi[0], 33))
    return float(np.max(np.abs(k))) if len(k) else 0.0


def _curve_length(gmsh, c: int) -> float:
    lo, hi = gmsh.model.getParametrizationBounds(1, c)
    t = np.linspace(lo[0], hi[0], 257)
    xyz = np.asarray(gmsh.model.getValue(1, c, t)).reshape(-1, 3)
    return float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum())


def _is_closed(gmsh, c: int) -> bool:
    ends = gmsh.model.getBoundary([(1, c)], oriented=False)
    return len({t for _, t in ends}) < 2


def _chain(gmsh, curves: list[int], to_plane) -> list[np.ndarray]:
    """The curves' line elements chained into closed rings of node coordinates (mapped into
    the plane by ``to_plane``)."""
    neighbours: dict[int, list[int]] = {}
    xy: dict[int, np.ndarray] = {}
    for c in curves:
        tags, coords, _ = gmsh.model.mesh.getNodes(1, c, includeBoundary=True)
        for t, x in zip(tags, to_plane(np.asarray(coords).reshape(-1, 3)), strict=True):
            xy[int(t)] = x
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
