"""What an analyst cares about: how accurately a mesh solves a problem (scikit-fem).

On an all-quad mesh, bilinear elements (``ElementQuad1``) solve the Poisson problem
``-laplace(u) = f`` with Dirichlet data from a known smooth solution, and the errors of the
discrete solution against it are measured in the L2 norm and the H1 seminorm (the gradient's
L2 norm). The solution is fitted to the mesh's bounding box ``[x0, x0 + W] x [y0, y0 + H]``:

    u(x, y) = sin(pi s) sin(pi t) + (s - t) / 2,   s = (x - x0) / W,  t = (y - y0) / H,

so ``f = pi**2 (1 / W**2 + 1 / H**2) sin(pi s) sin(pi t)`` and every domain sees about one
wave across it whatever its size. Errors are relative: divided by the L2 norm and H1 seminorm
of ``u`` over the mesh, so meshes of different domains compare. On a uniform grid of spacing
``h`` the L2 error falls as ``h**2`` and the H1 one as ``h`` (tested).

Quads are ``(Q, 4)`` node ids counter-clockwise (:mod:`freemesh.geom.planar`); a mesh with
triangles is refused (``ValueError``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freemesh.geom.mesh import Mesh


@dataclass(frozen=True)
class FEAccuracy:
    """Relative errors of the bilinear solution and the size of the problem."""

    l2_error: float
    h1_error: float
    nodes: int
    quads: int


def poisson_errors(mesh: Mesh, intorder: int = 4) -> FEAccuracy:
    """Solve the module's Poisson problem on ``mesh`` and measure its errors."""
    from skfem import (
        Basis,
        BilinearForm,
        ElementQuad1,
        Functional,
        LinearForm,
        MeshQuad,
        asm,
        condense,
        solve,
    )
    from skfem.helpers import dot, grad

    if len(mesh.triangles):
        raise ValueError("the FE check needs an all-quad mesh")
    nodes = np.asarray(mesh.nodes, dtype=np.float64)
    used = np.unique(mesh.quads)
    index = np.full(len(nodes), -1, dtype=np.int64)
    index[used] = np.arange(len(used))
    p, t = nodes[used].T.copy(), index[mesh.quads].T.copy()
    x0, y0 = p.min(axis=1)
    w, h = np.ptp(p, axis=1)
    k = math.pi**2 * (1.0 / w**2 + 1.0 / h**2)

    def parts(x):
        s, r = (x[0] - x0) / w, (x[1] - y0) / h
        ps, pr = math.pi * s, math.pi * r
        return s, r, np.sin(ps), np.sin(pr), np.cos(ps), np.cos(pr)

    def exact(x):
        s, r, ss, sr, _, _ = parts(x)
        return ss * sr + 0.5 * (s - r)

    def exact_grad(x):
        _, _, ss, sr, cs, cr = parts(x)
        return np.array([math.pi / w * cs * sr + 0.5 / w, math.pi / h * ss * cr - 0.5 / h])

    basis = Basis(MeshQuad(p, t), ElementQuad1(), intorder=intorder)

    @BilinearForm
    def laplace(u, v, _):
        return dot(grad(u), grad(v))

    @LinearForm
    def load(v, wp):
        _, _, ss, sr, _, _ = parts(wp.x)
        return k * ss * sr * v

    A, b = asm(laplace, basis), asm(load, basis)
    boundary = basis.get_dofs().all()
    x = basis.zeros()
    x[boundary] = exact(p[:, boundary])
    x = solve(*condense(A, b, x=x, D=boundary))
    uh = basis.interpolate(x)

    @Functional
    def l2(wp):
        return (wp["uh"] - exact(wp.x)) ** 2

    @Functional
    def h1(wp):
        d = grad(wp["uh"]) - exact_grad(wp.x)
        return dot(d, d)

    @Functional
    def norm_l2(wp):
        return exact(wp.x) ** 2

    @Functional
    def norm_h1(wp):
        g = exact_grad(wp.x)
        return dot(g, g)

    return FEAccuracy(
        l2_error=math.sqrt(l2.assemble(basis, uh=uh) / norm_l2.assemble(basis)),
        h1_error=math.sqrt(h1.assemble(basis, uh=uh) / norm_h1.assemble(basis)),
        nodes=len(used),
        quads=len(mesh.quads),
    )
