"""The element size a domain's boundary asks for, everywhere inside it.

Each boundary node asks for the mean length of its two segments (what Gmsh gives a point of
the boundary it meshes, :func:`freemesh.assess.baselines.gmsh_quad_mesh`). Inside, the size is
the inverse-distance-weighted mean (power 2) of the boundary nodes' sizes: constant when the
spacing is uniform, a smooth transition between a finely and a coarsely spaced part of the
boundary. It is sampled once on a regular grid over the bounding box and read by bilinear
interpolation, so a query costs the same whatever the domain.

Points are ``(x, y)`` in the domain's axes; rings as :class:`~freemesh.geom.domain.Domain`
holds them (any orientation works: only segment lengths and positions matter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freemesh.geom.compiled import kernel

#: Grid cells along the longer side of the bounding box, at most ...
MAX_CELLS = 128
#: ... and cells no smaller than this many times the shortest node size.
MIN_CELL_SIZES = 0.5


def node_sizes(rings: tuple[np.ndarray, ...] | list[np.ndarray]) -> np.ndarray:
    """Per boundary node (rings concatenated), the mean length of its two segments."""
    out = []
    for ring in rings:
        seg = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1)
        out.append(0.5 * (seg + np.roll(seg, 1)))
    return np.concatenate(out)


@kernel
def idw_grid(
    points: np.ndarray, sizes: np.ndarray, x0: float, y0: float, cell: float, nx: int, ny: int
) -> np.ndarray:
    """``(ny + 1, nx + 1)`` grid values, node ``(j, i)`` at ``(x0 + i cell, y0 + j cell)``: the
    mean of ``sizes`` weighted by the inverse squared distance to ``points``."""
    out = np.empty((ny + 1, nx + 1))
    n = len(points)
    for j in range(ny + 1):
        y = y0 + j * cell
        for i in range(nx + 1):
            x = x0 + i * cell
            num, den, exact = 0.0, 0.0, -1.0
            for k in range(n):
                dx, dy = points[k, 0] - x, points[k, 1] - y
                d2 = dx * dx + dy * dy
                if d2 == 0.0:
                    exact = sizes[k]
                    break
                w = 1.0 / d2
                num += w * sizes[k]
                den += w
            out[j, i] = exact if exact >= 0.0 else num / den
    return out


@kernel
def grid_value(grid: np.ndarray, x0: float, y0: float, cell: float, x: float, y: float) -> float:
    """Bilinear interpolation of ``grid`` (as :func:`idw_grid` lays it out) at ``(x, y)``,
    clamped to the grid's box."""
    ny, nx = grid.shape[0] - 1, grid.shape[1] - 1
    u = min(max((x - x0) / cell, 0.0), float(nx))
    v = min(max((y - y0) / cell, 0.0), float(ny))
    i = min(int(u), nx - 1)
    j = min(int(v), ny - 1)
    fu, fv = u - i, v - j
    return (
        (1.0 - fv) * ((1.0 - fu) * grid[j, i] + fu * grid[j, i + 1])
        + fv * ((1.0 - fu) * grid[j + 1, i] + fu * grid[j + 1, i + 1])
    )


def pulled_unit(scale: float, h: float, pull: float) -> float:
    """The local unit ``scale**(1 - pull) * h**pull``: eq. 13's unit ``scale`` (``|P_0 P_r1|``)
    pulled towards the size ``h`` the boundary asks for (``pull`` 0: the paper's, 1: ``h``)."""
    return scale ** (1.0 - pull) * h**pull


@dataclass(frozen=True)
class SizeField:
    """The sampled size field of one domain (module docstring)."""

    grid: np.ndarray
    x0: float
    y0: float
    cell: float

    @classmethod
    def from_rings(cls, rings: tuple[np.ndarray, ...] | list[np.ndarray]) -> SizeField:
        points = np.concatenate(rings).astype(np.float64)
        sizes = node_sizes(rings)
        lo, hi = points.min(axis=0), points.max(axis=0)
        extent = float(max(hi[0] - lo[0], hi[1] - lo[1]))
        cell = max(extent / MAX_CELLS, MIN_CELL_SIZES * float(sizes.min()))
        nx = max(1, math.ceil((hi[0] - lo[0]) / cell))
        ny = max(1, math.ceil((hi[1] - lo[1]) / cell))
        grid = idw_grid(points, sizes, float(lo[0]), float(lo[1]), cell, nx, ny)
        return cls(grid, float(lo[0]), float(lo[1]), cell)

    def __call__(self, x: float, y: float) -> float:
        return grid_value(self.grid, self.x0, self.y0, self.cell, float(x), float(y))
