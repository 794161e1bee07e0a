"""Small named geometries for the tests, degenerate ones included (after shapely's test commons).

Rings are (n, 2) float arrays, counter-clockwise unless the name says otherwise.
"""

from __future__ import annotations

import numpy as np


def grid_rectangle(w: int, h: int, step: float = 1.0) -> np.ndarray:
    """A w x h rectangle with a boundary point every ``step``, CCW from the origin."""
    nx, ny = round(w / step), round(h / step)
    bottom = [(i * step, 0.0) for i in range(nx)]
    right = [(w, j * step) for j in range(ny)]
    top = [(w - i * step, h) for i in range(nx)]
    left = [(0.0, h - j * step) for j in range(ny)]
    return np.array(bottom + right + top + left, dtype=float)


UNIT_SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
RECT_2X1 = np.array([[0, 0], [2, 0], [2, 1], [0, 1]], dtype=float)
RHOMBUS_60 = np.array([[0, 0], [1, 0], [1.5, np.sqrt(3) / 2], [0.5, np.sqrt(3) / 2]], dtype=float)
DEGENERATE = np.array([[0, 0], [1, 0], [2, 0], [1, 1e-300]], dtype=float)  # flat
L_SHAPE = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], dtype=float)
BOWTIE = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], dtype=float)


def square_with_hole(n: int = 8, hole: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """An n x n grid square (CCW, unit spacing) with a centred square hole (CW)."""
    outer = grid_rectangle(n, n)
    c = n / 2
    h = hole * n
    ring = grid_rectangle(round(h), round(h)) + (c - round(h) / 2)
    return outer, ring[::-1].copy()


def occ_file(path, build):
    """A CAD file (STEP, IGES or BREP by the extension of ``path``) of the shapes that
    ``build(gmsh.model.occ)`` makes, written by Gmsh's OCC kernel; returns ``path``."""
    import gmsh

    from freemesh.io.gmsh_lock import GMSH_LOCK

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
