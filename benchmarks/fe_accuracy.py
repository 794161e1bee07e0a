"""Solution accuracy on the paper's D1-D10: FreeMesh against Gmsh, same boundaries.

Each mesh solves the Poisson problem of :mod:`freemesh.assess.fe_accuracy` (bilinear quads,
scikit-fem); the relative L2 and H1 errors are printed per domain with the node counts, and
their means. FreeMesh meshes as ``freemesh mesh`` does (shipped policy, ladder, clean-up); Gmsh
DelQuad keeps the same boundary, and its mesh is used only when it is all-quad (it leaves
triangles on some domains: those rows say so). Errors depend on the node count: compare them
beside it (a mesh with fewer nodes is expected to have larger errors).

    python benchmarks/fe_accuracy.py [--domains D1 ... D10]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from freemesh.assess.baselines import gmsh_quad_mesh, load_as_given
from freemesh.assess.fe_accuracy import poisson_errors
from freemesh.extraction.attempts import mesh_until_done
from freemesh.extraction.policy import load_shipped_policy
from freemesh.io.domain_files import load_domain

PAPER = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "paper_domains"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domains", nargs="+", default=[f"D{i}" for i in range(1, 11)])
    args = ap.parse_args()
    if not PAPER.is_dir():
        raise SystemExit(f"error: the paper's domains are not at {PAPER}")
    policy = load_shipped_policy()
    print(f"{'domain':8} {'FM nodes':>8} {'FM L2':>9} {'FM H1':>9} {'DQ nodes':>8} {'DQ L2':>9} "
          f"{'DQ H1':>9}")  # fmt: skip
    fm_all, dq_all = [], []
    for name in args.domains:
        path = PAPER / f"{name}.json"
        fm = poisson_errors(mesh_until_done(load_domain(path), policy))
        fm_all.append(fm)
        dq_mesh = gmsh_quad_mesh(load_as_given(path), "delquad")
        if len(dq_mesh.triangles):
            print(f"{name:8} {fm.nodes:8d} {fm.l2_error:9.2e} {fm.h1_error:9.2e} "
                  f"{'(DelQuad left ' + str(len(dq_mesh.triangles)) + ' triangles)':>28}")
            continue
        dq = poisson_errors(dq_mesh)
        dq_all.append((fm, dq))
        print(f"{name:8} {fm.nodes:8d} {fm.l2_error:9.2e} {fm.h1_error:9.2e} {dq.nodes:8d} "
              f"{dq.l2_error:9.2e} {dq.h1_error:9.2e}")  # fmt: skip
    print(f"mean over all: FreeMesh L2 {np.mean([r.l2_error for r in fm_all]):.2e}, "
          f"H1 {np.mean([r.h1_error for r in fm_all]):.2e}")
    if dq_all:
        f, d = zip(*dq_all, strict=True)
        print(f"mean over the {len(dq_all)} domains DelQuad meshed all-quad: "
              f"FreeMesh L2 {np.mean([r.l2_error for r in f]):.2e} H1 "
              f"{np.mean([r.h1_error for r in f]):.2e} ({np.mean([r.nodes for r in f]):.0f} "
              f"nodes); DelQuad L2 {np.mean([r.l2_error for r in d]):.2e} H1 "
              f"{np.mean([r.h1_error for r in d]):.2e} ({np.mean([r.nodes for r in d]):.0f} nodes)")


if __name__ == "__main__":
    main()
