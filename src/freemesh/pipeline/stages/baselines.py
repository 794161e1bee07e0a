"""Stage ``baselines``: Gmsh Blossom and DelQuad on the configured domains, with the metrics."""

from __future__ import annotations

import argparse
from pathlib import Path

from freemesh.assess.baselines import gmsh_quad_mesh, load_as_given
from freemesh.assess.metrics import mesh_quality
from freemesh.io.files import write_json
from freemesh.io.mesh_files import write_mesh
from freemesh.pipeline import headline
from freemesh.pipeline.config import load_sections, plain
from freemesh.pipeline.stages.common import stage_main
from freemesh.pipeline.tracking import StageRun


@stage_main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("data/baselines"))
    args = ap.parse_args()
    (cfg,) = load_sections("baselines")
    with StageRun("baselines", {"baselines": plain(cfg)}) as run:
        rows = []
        for path in cfg.domains:
            domain = load_as_given(path)
            for method in cfg.methods:
                mesh = gmsh_quad_mesh(domain, method, seed=cfg.seed)
                write_mesh(mesh, args.out / "meshes" / f"{domain.name}_{method}.json")
                quality = mesh_quality(mesh)
                rows.append({"domain": domain.name, "method": method, **quality})
                rows[-1]["seconds"] = mesh.meta["seconds"]
        write_json(rows, args.out / "per_domain.json")
        # The mean of every metric per method (summary.json); two of them head metrics.json.
        summary = {}
        for method in cfg.methods:
            mine = [r for r in rows if r["method"] == method]
            summary[method] = {
                k: sum(r[k] for r in mine) / len(mine)
                for k, v in mine[0].items()
                if isinstance(v, int | float) and all(r[k] is not None for r in mine)
            }
            run.log_metrics(
                {f"baselines/{method}/{k}": float(v) for k, v in summary[method].items()}
            )
        write_json(summary, args.out / "summary.json")
        write_json(headline.baselines(summary), args.out / "metrics.json")


if __name__ == "__main__":
    main()
