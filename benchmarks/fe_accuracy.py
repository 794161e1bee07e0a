"""Solution accuracy: FreeMesh against Gmsh on the same boundaries (D1-D10 by default).

Each mesh solves the Poisson problem of :mod:`freemesh.assess.fe_accuracy` (bilinear quads,
scikit-fem); per domain the node count and the relative L2 and H1 errors of four meshes:
FreeMesh as ``freemesh mesh`` makes it (shipped policy, ladder, clean-up) and Gmsh DelQuad on the
same boundary (blank where it leaves triangles); then the all-quad pair on the boundary split
in two, FreeMesh (``refine(domain, 2)``) against DelQuad subdivided to all quads
(``gmsh-fullquad``: the same boundary nodes). Means over the domains where both of a pair
solved, and the H1 ratio. Errors fall with the node count (about as nodes^-1/2): read them beside
it.

    python benchmarks/fe_accuracy.py [--domains D1 ... D10 | path/to/domain.json ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from freemesh.assess.baselines import gmsh_quad_mesh, load_as_given
from freemesh.assess.fe_accuracy import poisson_errors
from freemesh.extraction.attempts import mesh_until_done
from freemesh.extraction.policy import load_shipped_policy
from freemesh.geom.generate import refine
from freemesh.io.domain_files import load_domain

PAPER = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "paper_domains"
PAIRS = (("FreeMesh", "DelQuad"), ("FreeMesh x2", "Gmsh all-quad"))


def _path(name: str) -> Path:
    return Path(name) if name.endswith(".json") else PAPER / f"{name}.json"


def row(path: Path, policy) -> dict:
    meshes = {
        "FreeMesh": mesh_until_done(load_domain(path), policy),
        "DelQuad": gmsh_quad_mesh(load_as_given(path), "delquad"),
        "FreeMesh x2": mesh_until_done(refine(load_domain(path), 2), policy),
        "Gmsh all-quad": gmsh_quad_mesh(load_as_given(path), "fullquad"),
    }
    out = {"domain": path.stem}
    for label, mesh in meshes.items():
        fe = poisson_errors(mesh) if not len(mesh.triangles) else None
        out[f"{label} nodes"] = fe.nodes if fe else np.nan
        out[f"{label} L2"] = fe.l2_error if fe else np.nan
        out[f"{label} H1"] = fe.h1_error if fe else np.nan
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domains", nargs="+", default=[f"D{i}" for i in range(1, 11)])
    args = ap.parse_args()
    paths = [_path(d) for d in args.domains]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise SystemExit(f"error: no such domain file: {', '.join(missing)}")
    policy = load_shipped_policy()
    table = pd.DataFrame([row(p, policy) for p in paths]).set_index("domain")
    cols = [c for c in table.columns if not c.endswith(" L2")]
    print(table[cols].to_string(float_format=lambda v: f"{v:.4g}"))
    for a, b in PAIRS:
        both = table[[f"{a} H1", f"{b} H1"]].dropna().index
        if not len(both):
            continue
        t = table.loc[both]
        print(
            f"{a} against {b} on {len(both)} domains: nodes {t[f'{a} nodes'].mean():.0f} / "
            f"{t[f'{b} nodes'].mean():.0f}, L2 {t[f'{a} L2'].mean():.4g} / "
            f"{t[f'{b} L2'].mean():.4g}, H1 {t[f'{a} H1'].mean():.4g} / {t[f'{b} H1'].mean():.4g} "
            f"(ratio {t[f'{a} H1'].mean() / t[f'{b} H1'].mean():.3f})"
        )


if __name__ == "__main__":
    main()
