"""The FE check (freemesh.assess.fe_accuracy): convergence on uniform grids, scale invariance."""

from __future__ import annotations

import numpy as np
import pytest

from freemesh.assess.fe_accuracy import poisson_errors
from freemesh.geom.mesh import Mesh


def grid(n: int, w: float = 3.0, h: float = 2.0, x0: float = 0.0) -> Mesh:
    xs, ys = np.meshgrid(np.linspace(x0, x0 + w, n + 1), np.linspace(0.0, h, n + 1))
    nodes = np.c_[xs.ravel(), ys.ravel()]
    quads = [
        [j * (n + 1) + i, j * (n + 1) + i + 1, (j + 1) * (n + 1) + i + 1, (j + 1) * (n + 1) + i]
        for j in range(n)
        for i in range(n)
    ]
    return Mesh(nodes, np.array(quads))


def test_bilinear_quads_converge_at_their_known_rates():
    """Halving h divides the L2 error by 4 and the H1 error by 2 (bilinear elements)."""
    coarse, fine = poisson_errors(grid(8)), poisson_errors(grid(16))
    assert coarse.l2_error / fine.l2_error == pytest.approx(4.0, rel=0.05)
    assert coarse.h1_error / fine.h1_error == pytest.approx(2.0, rel=0.05)
    assert (fine.nodes, fine.quads) == (289, 256)
    assert 0.0 < fine.l2_error < 0.01 and 0.0 < fine.h1_error < 0.1


def test_errors_are_relative_to_the_domain():
    """The solution follows the bounding box: a moved and scaled grid has the same errors."""
    a = poisson_errors(grid(8))
    b = poisson_errors(grid(8, w=300.0, h=200.0, x0=-50.0))
    assert b.l2_error == pytest.approx(a.l2_error, rel=1e-6)
    assert b.h1_error == pytest.approx(a.h1_error, rel=1e-6)


def test_a_mesh_with_triangles_is_refused():
    mesh = grid(2)
    mixed = Mesh(mesh.nodes, mesh.quads, triangles=np.array([[0, 1, 3]]))
    with pytest.raises(ValueError, match="all-quad"):
        poisson_errors(mixed)
