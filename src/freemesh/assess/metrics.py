"""The seven mesh quality metrics of the paper (Table 4), as ``freemesh quality --json`` has them.

Conventions follow :mod:`freemesh.geom.planar`: points are ``float64`` ``(..., 2)`` in y-up axes and
quads are ``(Q, 4, 2)`` corner arrays listed counter-clockwise (positive signed area). Corner
``i`` of a quad is ``P[i]``; edge ``i`` runs from ``P[i]`` to ``P[i+1]``. Every per-quad function
is pure and vectorised over the leading axis and returns one value per quad.

Scaled Jacobian, stretch and taper are Verdict's quad measures (Pébay et al., 2008; the library
behind VTK's ``vtkMeshQuality``), which the paper says it used, with these deliberate differences:

* **Orientation.** The corner Jacobians use the signed 2D cross product, so a clockwise
  (inverted) quad gets a negative scaled Jacobian (-1 for a clockwise square). Verdict instead
  projects the corner normals on the quad's own centre normal, which flips with the quad, so VTK
  reports +1 for a clockwise square. For every quad with positive signed area (convex or not) the
  two agree; for a quad with negative signed area VTK gives what we give for the same quad with
  its corners reversed, while for a convex one we give minus its *largest* corner sine.
* **Collapsed quads.** A quad with a zero-length edge has scaled Jacobian 0. Verdict does the
  same except when the *last two* corners coincide, which it then scores as a triangle.
* **All four corners coincident.** Stretch is 0 here (the worst value); Verdict returns its
  ``VERDICT_DBL_MAX`` (1e30), which would read as an excellent element and wreck the mean.
  Taper keeps Verdict's 1e30 whenever it is undefined: it is already the worst direction, and
  unlike ``inf`` it stays valid JSON.

Stretch is reported as Verdict defines it, ``sqrt(2) * shortest edge / longest diagonal``, which
is 1 for a square and *higher is better*, although the paper's result tables mark it "Stretch (L)"
(lower is better). We keep Verdict's sense, as CONTRACTS.md states.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from freemesh.geom.mesh import Mesh, boundary_node_mask, node_valence
from freemesh.geom.planar import convex_mask, corner_angles, cross2
from freemesh.geom.quality import element_quality

#: Verdict's ``VERDICT_DBL_MIN``: lengths below it count as zero.
VERDICT_DBL_MIN = 1.0e-30
#: Verdict's ``VERDICT_DBL_MAX``: the value of a measure whose denominator vanishes.
VERDICT_DBL_MAX = 1.0e30

#: Keys of :func:`mesh_quality`, in the order CONTRACTS.md lists them.
QUALITY_KEYS = (
    "quads",
    "triangles",
    "singularity",
    "element_quality",
    "min_angle_dev",
    "max_angle_dev",
    "scaled_jacobian",
    "stretch",
    "taper",
    "non_convex_quads",
    "min_scaled_jacobian",
)


def _as_quads(quads: np.ndarray) -> np.ndarray:
    q = np.asarray(quads, dtype=np.float64)
    if q.ndim != 3 or q.shape[1:] != (4, 2):
        raise ValueError(f"quads must have shape (Q, 4, 2), got {q.shape}")
    return q


def _edges(quads: np.ndarray) -> np.ndarray:
    """Edge vectors ``P[i+1] - P[i]``, shape ``(Q, 4, 2)``."""
    return np.roll(quads, -1, axis=-2) - quads


def scaled_jacobian(quads: np.ndarray) -> np.ndarray:
    """Verdict's quad scaled Jacobian with a signed orientation, in ``[-1, 1]``.

    At each corner the Jacobian ``cross(P[i+1] - P[i], P[i-1] - P[i])`` is divided by the two
    edge lengths, i.e. the sine of the corner angle taken with its sign; the quad's value is the
    minimum over its corners. 0 if any edge has zero length.
    """
    q = _as_quads(quads)
    e = _edges(q)
    e_prev = np.roll(e, 1, axis=-2)
    lengths = np.linalg.norm(e, axis=-1)
    lengths_prev = np.roll(lengths, 1, axis=-1)
    # cross(e_i, -e_{i-1}) is the corner Jacobian at P[i]; it equals cross(e_{i-1}, e_i).
    jac = cross2(e_prev, e)
    collapsed = np.any(lengths < VERDICT_DBL_MIN, axis=-1)
    denom = np.where(collapsed[:, None], 1.0, lengths * lengths_prev)
    sj = np.min(jac / denom, axis=-1)
    # Round-off can push |sin| a hair past 1 for near-right angles.
    return np.where(collapsed, 0.0, np.clip(sj, -1.0, 1.0))


def stretch(quads: np.ndarray) -> np.ndarray:
    """Verdict's quad stretch: ``sqrt(2) * shortest edge / longest diagonal`` (1 for a square).

    0 when all four corners coincide (Verdict would give 1e30 there, see the module docstring).
    """
    q = _as_quads(quads)
    min_edge_sq = np.min(np.sum(_edges(q) ** 2, axis=-1), axis=-1)
    d02 = np.sum((q[:, 2] - q[:, 0]) ** 2, axis=-1)
    d13 = np.sum((q[:, 3] - q[:, 1]) ** 2, axis=-1)
    max_diag_sq = np.maximum(d02, d13)
    # Verdict tests the *squared* diagonal against DBL_MIN; do the same so the cut-off matches.
    degenerate = max_diag_sq < VERDICT_DBL_MIN
    safe = np.where(degenerate, 1.0, max_diag_sq)
    return np.where(degenerate, 0.0, np.sqrt(2.0) * np.sqrt(min_edge_sq / safe))


def taper(quads: np.ndarray) -> np.ndarray:
    """Verdict's quad taper ``|X12| / min(|X1|, |X2|)`` (0 for a parallelogram, lower is better).

    ``X1``, ``X2`` and ``X12`` are (four times) the coefficients of the bilinear map
    ``x(s, t) = X0 + X1 s + X2 t + X12 s t`` of the quad: ``X1 = (P1 - P0) + (P2 - P3)``,
    ``X2 = (P2 - P1) + (P3 - P0)``, ``X12 = (P0 - P1) + (P2 - P3)``; the common factor cancels.
    1e30 when ``min(|X1|, |X2|)`` vanishes, as in Verdict.
    """
    q = _as_quads(quads)
    p0, p1, p2, p3 = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    x1 = np.linalg.norm((p1 - p0) + (p2 - p3), axis=-1)
    x2 = np.linalg.norm((p2 - p1) + (p3 - p0), axis=-1)
    x12 = np.linalg.norm((p0 - p1) + (p2 - p3), axis=-1)
    lo = np.minimum(x1, x2)
    degenerate = lo < VERDICT_DBL_MIN
    t = x12 / np.where(degenerate, 1.0, lo)
    return np.where(degenerate, VERDICT_DBL_MAX, np.minimum(t, VERDICT_DBL_MAX))


def min_angle_deviation(quads: np.ndarray) -> np.ndarray:
    """``|smallest interior angle - 90|`` in degrees for every quad."""
    return np.abs(np.min(corner_angles(_as_quads(quads)), axis=-1) - 90.0)


def max_angle_deviation(quads: np.ndarray) -> np.ndarray:
    """``|largest interior angle - 90|`` in degrees for every quad."""
    return np.abs(np.max(corner_angles(_as_quads(quads)), axis=-1) - 90.0)


def non_convex(quads: np.ndarray) -> np.ndarray:
    """Whether a quad has a corner whose turn is not strictly left (``cross <= 0``).

    This flags reflex corners, inverted (clockwise) quads and collapsed corners alike: all three
    break the bilinear map a finite element solver relies on.
    """
    return ~convex_mask(_as_quads(quads), 0.0)


def singularity(mesh: Mesh) -> int:
    """Number of interior nodes whose number of distinct incident edges is not 4.

    Boundary edges are those used by exactly one element, quads and triangles together; a node on
    any of them is a boundary node. Nodes used by no element are ignored.
    """
    n = len(mesh.nodes)
    used = np.zeros(n, dtype=bool)
    used[mesh.quads.reshape(-1)] = True
    used[mesh.triangles.reshape(-1)] = True
    valence = node_valence(n, mesh.quads, mesh.triangles)
    interior = used & ~boundary_node_mask(n, mesh.quads, mesh.triangles)
    return int(np.count_nonzero(interior & (valence != 4)))


def mesh_quality(mesh: Mesh) -> dict[str, Any]:
    """The ``freemesh quality --json`` object (CONTRACTS.md), keys in the contract's order.

    Means are over quads only; with no quads every mean (and ``min_scaled_jacobian``) is ``None``,
    and so is a value that does not exist for the mesh's degenerate quads (NaN). Values are plain
    Python ``int``/``float`` (never NaN) so the dict serialises as strict JSON.
    """
    with np.errstate(all="ignore"):  # degenerate quads: their NaN is reported as None
        return _mesh_quality(mesh)


def _mesh_quality(mesh: Mesh) -> dict[str, Any]:
    pts = mesh.quad_points()
    n_quads = len(pts)

    def finite(value: float) -> float | None:
        return value if np.isfinite(value) else None

    def mean(values: np.ndarray) -> float | None:
        return finite(float(np.mean(values))) if n_quads else None

    # Every per-quad function accepts an empty (0, 4, 2) batch, so no special case is needed.
    sj = scaled_jacobian(pts)
    return {
        "quads": n_quads,
        "triangles": len(mesh.triangles),
        "singularity": singularity(mesh),
        "element_quality": mean(element_quality(pts)),
        "min_angle_dev": mean(min_angle_deviation(pts)),
        "max_angle_dev": mean(max_angle_deviation(pts)),
        "scaled_jacobian": mean(sj),
        "stretch": mean(stretch(pts)),
        "taper": mean(taper(pts)),
        "non_convex_quads": int(np.count_nonzero(non_convex(pts))),
        "min_scaled_jacobian": finite(float(np.min(sj))) if n_quads else None,
    }
