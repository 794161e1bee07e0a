"""Stage ``fnn_train``: the FNN policy (eq. 20-21) trained on the extracted samples."""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from freemesh.errors import ConfigError
from freemesh.io.files import write_csv, write_json
from freemesh.learn.fnn import train_fnn
from freemesh.pipeline import headline
from freemesh.pipeline.config import load_sections, plain
from freemesh.pipeline.stages.common import stage_main
from freemesh.pipeline.tracking import StageRun


@stage_main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=Path, default=Path("data/samples/samples.parquet"))
    ap.add_argument("--out", type=Path, default=Path("data/fnn"))
    args = ap.parse_args()
    (cfg,) = load_sections("fnn")
    samples = pd.read_parquet(args.samples)
    if len(samples) < 2:
        raise ConfigError(
            f"{len(samples)} training sample(s) in {args.samples}: no A2C episode "
            "qualified; lower extraction.threshold or extraction.min_elements"
        )
    with StageRun("fnn_train", {"fnn": plain(cfg)}) as run:
        policy, history = train_fnn(samples, cfg)
        policy.save(args.out / "policy.npz")
        write_csv(pd.DataFrame(history), args.out / "history.csv")
        final = {k: v for k, v in policy.meta.items() if k != "config"}
        write_json(final, args.out / "summary.json")
        write_json(headline.fnn(final), args.out / "metrics.json")
        run.log_series(
            {
                f"fnn/{k}": [(h["epoch"], h[k]) for h in history]
                for k in ("loss", "val_loss", "val_type_accuracy", "val_point_rmse")
            }
        )
        run.log_metrics({f"fnn/final_{k}": float(v) for k, v in final.items()})


if __name__ == "__main__":
    main()
