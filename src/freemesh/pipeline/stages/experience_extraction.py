"""Stage ``experience_extraction``: the qualifying A2C episodes become samples (Table 5)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from freemesh.io.episodes import read_meshes
from freemesh.io.files import write_csv, write_json, write_parquet
from freemesh.learn.experience import samples_from_episodes
from freemesh.pipeline import headline
from freemesh.pipeline.config import load_sections, plain
from freemesh.pipeline.stages.common import stage_main
from freemesh.pipeline.tracking import StageRun


@stage_main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--episodes", type=Path, default=Path("data/a2c/episodes.npz"))
    ap.add_argument("--out", type=Path, default=Path("data/samples"))
    args = ap.parse_args()
    (cfg,) = load_sections("extraction")
    with StageRun("experience_extraction", {"extraction": plain(cfg)}) as run:
        samples, table = samples_from_episodes(read_meshes(args.episodes), cfg)
        write_parquet(samples, args.out / "samples.parquet")
        write_csv(pd.DataFrame(table), args.out / "episodes.csv")
        valid = sum(r["valid_elements"] for r in table)
        metrics = {
            "samples": len(samples),
            "episodes_used": len(table),
            "valid_elements": valid,
            "samples_per_element": len(samples) / max(valid, 1),
            "mean_quality": float(np.mean(samples["quality"])) if len(samples) else 0.0,
        }
        types = {str(k): int(v) for k, v in samples["type"].value_counts().items()}
        write_json(metrics | {"type_counts": types}, args.out / "summary.json")
        write_json(headline.samples(len(samples)), args.out / "metrics.json")
        run.log_metrics({f"extraction/{k}": float(v) for k, v in metrics.items()})
        run.log_artifact(args.out / "episodes.csv")


if __name__ == "__main__":
    main()
