"""Stage ``fnn_train``: the FNN policy (eq. 20-21) trained on the extracted samples."""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from freemesh.fnn import FNNConfig, train_fnn
from freemesh.stages.common import dataclass_from, load_params, write_csv, write_json


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=Path, default=Path("data/samples/samples.parquet"))
    ap.add_argument("--out", type=Path, default=Path("data/fnn"))
    args = ap.parse_args()
    cfg = dataclass_from(FNNConfig, load_params("fnn"))
    policy, history = train_fnn(pd.read_parquet(args.samples), cfg)
    args.out.mkdir(parents=True, exist_ok=True)
    policy.save(args.out / "policy.npz")
    write_csv(pd.DataFrame(history), args.out / "history.csv")
    write_json({k: v for k, v in policy.meta.items() if k != "config"}, args.out / "metrics.json")


if __name__ == "__main__":
    main()
