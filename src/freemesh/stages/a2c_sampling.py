"""Stage ``a2c_sampling``: Algorithm 1 on the training domains; episodes and Fig. 25 curves."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from freemesh import a2c
from freemesh.domain import load_domain
from freemesh.stages.common import dataclass_from, load_params, write_csv, write_json, write_meshes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("data/a2c"))
    args = ap.parse_args()
    params = dict(load_params("a2c"))
    domains = [load_domain(p) for p in params.pop("domains")]
    cfg = dataclass_from(a2c.A2CConfig, params)
    model, records = a2c.train(domains, cfg)
    args.out.mkdir(parents=True, exist_ok=True)
    a2c.save(model, args.out / "model.pt", cfg)
    write_meshes(records, args.out / "episodes.npz")
    curve = pd.DataFrame([{k: v for k, v in r.items() if np.isscalar(v)} for r in records])
    write_csv(curve, args.out / "curve.csv")
    write_json(a2c.summary(records), args.out / "metrics.json")


if __name__ == "__main__":
    main()
