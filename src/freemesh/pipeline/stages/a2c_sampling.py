"""Stage ``a2c_sampling``: Algorithm 1 on the training domains; episodes and Fig. 25 curves."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from freemesh.io.domain_files import load_domain
from freemesh.io.episodes import write_meshes
from freemesh.io.files import write_csv, write_json
from freemesh.learn import a2c
from freemesh.pipeline import headline
from freemesh.pipeline.config import load_sections, plain
from freemesh.pipeline.stages.common import stage_main
from freemesh.pipeline.tracking import StageRun

SERIES = [
    "return",
    "elements",
    "elements_q0",
    "elements_q03",
    "elements_q05",
    "elements_q07",
    "steps",
    "valid_steps",
]


@stage_main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("data/a2c"))
    args = ap.parse_args()
    (cfg,) = load_sections("a2c")
    with StageRun("a2c_sampling", {"a2c": plain(cfg)}) as run:
        model, records = a2c.train([load_domain(p) for p in cfg.domains], cfg)
        a2c.save(model, args.out / "model.pt", cfg)
        write_meshes(records, args.out / "episodes.npz")
        curve = pd.DataFrame([{k: v for k, v in r.items() if np.isscalar(v)} for r in records])
        write_csv(curve, args.out / "curve.csv")
        summary = a2c.summary(records)
        write_json(summary, args.out / "summary.json")
        write_json(headline.a2c(summary), args.out / "metrics.json")
        run.log_series({f"a2c/{k}": list(enumerate(curve[k].astype(float))) for k in SERIES})
        run.log_metrics({f"a2c/{k}": float(v) for k, v in summary.items()})
        run.log_artifact(args.out / "curve.csv")


if __name__ == "__main__":
    main()
