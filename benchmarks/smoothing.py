"""Smoothers compared on the same meshes: none, Laplacian, guarded ("smart") Laplacian, and
Laplacian followed by the worst-quad optimisation (:mod:`freemesh.extraction.worst_quads`).

Each domain is meshed once by the shipped policy without clean-up or smoothing
(``smoothing: none``, ``optimize_below: 0``); every smoother then moves the same nodes of the
same quads, the boundary fixed. Printed per smoother: the seven metrics' means over the domains
(quads weighted per domain), the worst scaled Jacobian over all of them, how many domains have a
quad below scaled Jacobian 0.4, and the smoothing seconds in total (compiled code loaded
before the clock starts).

    python benchmarks/smoothing.py [--domains PATH ...]   (default: D1-D10 and domains/val_*,
                                                         domains/test_*)
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from freemesh.assess.evaluation import SEVEN
from freemesh.assess.metrics import mesh_quality
from freemesh.extraction.attempts import mesh_until_done
from freemesh.extraction.mesher import MesherConfig
from freemesh.extraction.policy import load_shipped_policy
from freemesh.extraction.smoothing import smooth
from freemesh.geom.mesh import boundary_node_mask
from freemesh.io.domain_files import load_domain

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT.parent / "shared" / "benchmarks" / "paper_domains"
#: (name, method, iterations, optimize_below)
SMOOTHERS = (
    ("none", "none", 0, 0.0),
    ("laplacian", "laplacian", 30, 0.0),
    ("smart", "smart", 30, 0.0),
    ("laplacian+worst", "laplacian", 30, 0.5),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domains", nargs="+", type=Path)
    args = ap.parse_args()
    paths = args.domains or [
        *sorted(PAPER.glob("D*.json")),
        *sorted((ROOT / "domains").glob("val_*.json")),
        *sorted((ROOT / "domains").glob("test_*.json")),
    ]
    policy = load_shipped_policy()
    bare = replace(MesherConfig(), smoothing="none", optimize_below=0.0, cleanup=False)
    rows = []
    for path in paths:
        mesh = mesh_until_done(load_domain(path), policy, bare)
        fixed = boundary_node_mask(len(mesh.nodes), mesh.quads, mesh.triangles)
        for name, method, iterations, below in SMOOTHERS:
            if not rows:  # the first call of each loads its compiled code: not timed
                smooth(mesh.nodes, mesh.quads, fixed, method, iterations, optimize_below=below)
            t0 = time.perf_counter()
            nodes = smooth(mesh.nodes, mesh.quads, fixed, method, iterations, optimize_below=below)
            seconds = time.perf_counter() - t0
            q = mesh_quality(replace(mesh, nodes=nodes))
            rows.append({"domain": path.stem, "smoother": name, "seconds": seconds,
                         "min_sj": q["min_scaled_jacobian"],
                         **{k: q[k] for k in SEVEN}})  # fmt: skip
    table = pd.DataFrame(rows)
    out = table.groupby("smoother", sort=False)[SEVEN].mean()
    out["worst_sj"] = table.groupby("smoother", sort=False)["min_sj"].min()
    out["domains_below_0.4"] = table.groupby("smoother", sort=False)["min_sj"].apply(
        lambda s: int(np.sum(s < 0.4))
    )
    out["seconds"] = table.groupby("smoother", sort=False)["seconds"].sum()
    print(f"{table['domain'].nunique()} domains, the shipped policy's unsmoothed meshes")
    print(out.to_string(float_format=lambda v: f"{v:.4f}"))


if __name__ == "__main__":
    main()
