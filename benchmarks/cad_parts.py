"""CAD parts at a target size: FreeMesh (``freemesh mesh PART --size H``) beside Gmsh DelQuad
meshing the same CAD file at the same size with its own discretisation.

The parts: the issue's plate (100 x 60, corners rounded r = 8, holes r = 10 at (30, 30) and
r = 7 at (72, 30)) written as STEP by Gmsh's OCC kernel; the DXF bracket of examples/ (80 x 50,
its right side a bulge arc, a hole r = 8); and a STEP part of three faces, regions of one mesh
(a 60 x 40 plate, the disk r = 10 filling its hole, a 30 x 20 tab on its right edge); or any
STEP/IGES/BREP/DXF files given (Gmsh reads no DXF: its contours are handed to Gmsh as the same
OCC lines, circle arcs and splines). Both sides use the same sizing rule: ``H`` on straight
curves, 12 segments per turn on curved ones, none below ``H / 8`` (Gmsh: OCC import, faces
fragmented, ``Mesh.MeshSizeMin = H / 8``, ``Mesh.MeshSizeMax = H``,
``Mesh.MeshSizeFromCurvature = 12``, ``Mesh.Algorithm = 8``, Blossom recombination:
quad-dominant, triangles may stay). Printed per part and size: the seven metrics,
quads and triangles, worst scaled Jacobian, seconds (FreeMesh: reading, discretising, meshing
and clean-up, i.e. all of ``freemesh.mesh``; Gmsh: its ``generate(2)``), elements per second and
the ratio.

    python benchmarks/cad_parts.py [--size 4 2 1] [--parts part.step ...]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

import freemesh
from freemesh.assess.evaluation import SEVEN
from freemesh.assess.metrics import mesh_quality
from freemesh.geom.mesh import Mesh
from freemesh.io.dxf import read_contours
from freemesh.io.gmsh_lock import GMSH_LOCK

#: The DXF part is the bracket of examples/ (an 80 x 50 outline with a bulge arc and a hole).
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _occ_write(path: Path, build) -> Path:
    """A CAD file written by Gmsh's OCC kernel from ``build(occ)``."""
    import gmsh

    with GMSH_LOCK:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            build(gmsh.model.occ)
            gmsh.model.occ.synchronize()
            gmsh.write(str(path))
        finally:
            gmsh.finalize()
    return path


def write_plate(path: Path) -> Path:
    def build(occ):
        plate = occ.addRectangle(0, 0, 0, 100, 60, roundedRadius=8)
        holes = [(2, occ.addDisk(30, 30, 0, 10, 10)), (2, occ.addDisk(72, 30, 0, 7, 7))]
        occ.cut([(2, plate)], holes)

    return _occ_write(path, build)


def write_three_faces(path: Path) -> Path:
    def build(occ):
        plate = occ.addRectangle(0, 0, 0, 60, 40)
        disk = occ.addDisk(30, 20, 0, 10, 10)
        occ.cut([(2, plate)], [(2, disk)], removeTool=False)
        occ.addRectangle(60, 0, 0, 30, 20)

    return _occ_write(path, build)


def _occ_from_dxf(gmsh, path: Path) -> None:
    """The DXF drawing's contours as OCC curves and one plane surface (Gmsh reads no DXF):
    segments as lines, arcs as circle arcs of at most 90 degrees each."""
    occ = gmsh.model.occ
    loops = []
    for contour in read_contours(path):
        curves = []
        for x0, y0, x1, y1, cx, cy, a0, sweep, r, spline in contour:
            if spline is not None:
                pts = [occ.addPoint(x, y, 0) for x, y in spline[:: max(1, len(spline) // 64)]]
                curves.append(occ.addSpline([*pts, pts[0]] if x0 == x1 and y0 == y1 else pts))
                continue
            if not r:
                curves.append(occ.addLine(occ.addPoint(x0, y0, 0), occ.addPoint(x1, y1, 0)))
                continue
            parts = max(1, int(np.ceil(abs(sweep) / (np.pi / 2) - 1e-9)))
            centre = occ.addPoint(cx, cy, 0)
            for k in range(parts):
                a, b = a0 + sweep * k / parts, a0 + sweep * (k + 1) / parts
                start = occ.addPoint(cx + r * np.cos(a), cy + r * np.sin(a), 0)
                end = occ.addPoint(cx + r * np.cos(b), cy + r * np.sin(b), 0)
                curves.append(occ.addCircleArc(start, centre, end))
        loops.append(occ.addCurveLoop(curves))
    occ.synchronize()
    areas = []
    for loop in loops:
        face = occ.addPlaneSurface([loop])
        occ.synchronize()
        areas.append(occ.getMass(2, face))
        occ.remove([(2, face)])
    order = np.argsort(areas)[::-1]
    occ.addPlaneSurface([loops[k] for k in order])
    occ.removeAllDuplicates()
    occ.synchronize()


def gmsh_delquad(path: Path, size: float) -> tuple[Mesh, float]:
    import gmsh

    with GMSH_LOCK:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.option.setNumber("General.NumThreads", 1)
            if path.suffix.lower() == ".dxf":
                _occ_from_dxf(gmsh, path)
            else:
                gmsh.model.occ.importShapes(str(path))
                faces = gmsh.model.occ.getEntities(2)
                if len(faces) > 1:
                    gmsh.model.occ.fragment(faces[:1], faces[1:])
            gmsh.model.occ.synchronize()
            for name, value in (("Mesh.MeshSizeMin", size / 8), ("Mesh.MeshSizeMax", size),
                                ("Mesh.MeshSizeFromCurvature", 12),
                                ("Mesh.Algorithm", 8), ("Mesh.RecombineAll", 1),
                                ("Mesh.RecombinationAlgorithm", 1)):  # fmt: skip
                gmsh.option.setNumber(name, value)
            t0 = time.perf_counter()
            gmsh.model.mesh.generate(2)
            seconds = time.perf_counter() - t0
            tags, coords, _ = gmsh.model.mesh.getNodes()
            index = np.full(int(tags.max()) + 1, -1)
            index[tags] = np.arange(len(tags))
            types, _, nodes = gmsh.model.mesh.getElements(2)
            conn = dict(zip(types, nodes, strict=True))
            quads = index[np.asarray(conn.get(3, []), dtype=np.int64)].reshape(-1, 4)
            tris = index[np.asarray(conn.get(2, []), dtype=np.int64)].reshape(-1, 3)
        finally:
            gmsh.finalize()
    xy = np.asarray(coords).reshape(-1, 3)[:, :2]
    return Mesh(nodes=xy, quads=quads, triangles=tris).oriented(), seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", nargs="+", type=float, default=[4.0, 2.0, 1.0])
    ap.add_argument("--parts", nargs="+", type=Path)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    parts = args.parts or [
        write_plate(tmp / "plate.step"),
        EXAMPLES / "bracket.dxf",
        write_three_faces(tmp / "three_faces.step"),
    ]
    freemesh.mesh(parts[0], size=max(args.size))  # compiled code loaded before the clock
    rows = []
    for part in parts:
        for h in args.size:
            t0 = time.perf_counter()
            fm = freemesh.mesh(part, size=h)
            fm_s = time.perf_counter() - t0
            dq, dq_s = gmsh_delquad(part, h)
            for name, mesh, s in (("freemesh", fm, fm_s), ("gmsh-delquad", dq, dq_s)):
                q = mesh_quality(mesh)
                rows.append({"part": part.stem, "size": h, "method": name, "quads": q["quads"],
                             "triangles": q["triangles"], **{k: q[k] for k in SEVEN},
                             "worst_sj": q["min_scaled_jacobian"], "seconds": s,
                             "el/s": mesh.n_elements / s})  # fmt: skip
    table = pd.DataFrame(rows).set_index(["part", "size", "method"])
    print(table.to_string(float_format=lambda v: f"{v:.4g}"))
    el = table["quads"] + table["triangles"]
    for (part, h), sub in table.groupby(level=[0, 1]):
        fm, dq = sub.xs("freemesh", level=2), sub.xs("gmsh-delquad", level=2)
        print(f"{part} size {h:g}: FreeMesh {float(fm['el/s'].iloc[0]):.0f} el/s, DelQuad "
              f"{float(dq['el/s'].iloc[0]):.0f} el/s, ratio "
              f"{float(fm['el/s'].iloc[0]) / float(dq['el/s'].iloc[0]):.3f}; elements "
              f"{int(el.loc[(part, h, 'freemesh')])} / {int(el.loc[(part, h, 'gmsh-delquad')])}")


if __name__ == "__main__":
    main()
