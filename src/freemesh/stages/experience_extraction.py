"""Stage ``experience_extraction``: the qualifying A2C episodes become samples (Table 5)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from freemesh.experience import ExtractionConfig, samples_from_episodes
from freemesh.stages.common import (
    dataclass_from,
    load_params,
    read_meshes,
    write_csv,
    write_json,
    write_parquet,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--episodes", type=Path, default=Path("data/a2c/episodes.npz"))
    ap.add_argument("--out", type=Path, default=Path("data/samples"))
    args = ap.parse_args()
    params = dict(load_params("extraction"))
    max_episodes = params.pop("max_episodes", None)
    cfg = dataclass_from(ExtractionConfig, params)
    samples, table = samples_from_episodes(read_meshes(args.episodes), cfg, max_episodes)
    write_parquet(samples, args.out / "samples.parquet")
    write_csv(pd.DataFrame(table), args.out / "episodes.csv")
    valid = sum(r["valid_elements"] for r in table)
    write_json(
        {
            "samples": len(samples),
            "episodes_used": len(table),
            "valid_elements": valid,
            "samples_per_element": len(samples) / max(valid, 1),
            "type_counts": {str(k): int(v) for k, v in samples["type"].value_counts().items()},
            "mean_quality": float(np.mean(samples["quality"])) if len(samples) else 0.0,
        },
        args.out / "metrics.json",
    )


if __name__ == "__main__":
    main()
