"""A2C (Algorithm 1) under a profile of ``conf/``, with Fig. 25's figures of its last episodes.

Prints the mean elements per episode over the last ``--window`` episodes and those with eta_e
above 0.3, 0.5 and 0.7 (Fig. 25: about 75 and 22 at the end of the paper's training), the
episodes that filled the domain, the mean steps per episode, the learnt sigma at the end
(``a2c.learn_std``) and the wall time; ``--out`` also writes the episodes (``episodes.npz``, as
the ``a2c_sampling`` stage) and the figures (``summary.json``).

    python benchmarks/a2c_paper.py [--profile paper] [--episodes 1000] [--seed 0]
        [--set a2c.learn_std=false ...] [--out DIR]

``--set`` takes Hydra overrides of conf/ (one fix of the paper profile off at a time, say).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from freemesh.io.domain_files import load_domain
from freemesh.io.episodes import write_meshes
from freemesh.learn import a2c
from freemesh.pipeline.config import build, compose, section_class

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--profile", default="paper")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--window", type=int, default=100)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    raw = compose([f"profile={args.profile}", *args.set], config_dir=ROOT / "conf")
    cfg = build(section_class("a2c"), raw["a2c"], "a2c")
    cfg = dataclasses.replace(cfg, episodes=args.episodes, seed=args.seed)
    domains = [load_domain(ROOT / p) for p in cfg.domains]
    start = time.perf_counter()
    model, records = a2c.train(domains, cfg)
    seconds = time.perf_counter() - start
    last = records[-args.window :]
    out = {
        "profile": args.profile,
        "overrides": args.set,
        "episodes": len(records),
        "seed": args.seed,
        "window": len(last),
        **{
            f"last_{k}": float(np.mean([r[k] for r in last]))
            for k in ("elements", "elements_q03", "elements_q05", "elements_q07", "steps")
        },
        "last_return": float(np.mean([r["return"] for r in last])),
        "finished_episodes": int(sum(r["terminated"] for r in records)),
        "finished_last_window": int(sum(r["terminated"] for r in last)),
        "sigma_end": None if model.log_std is None else model.std().tolist(),
        "seconds": round(seconds, 1),
    }
    print(json.dumps(out, indent=1))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        write_meshes(records, args.out / "episodes.npz")
        a2c.save(model, args.out / "model.pt", cfg)
        (args.out / "summary.json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
