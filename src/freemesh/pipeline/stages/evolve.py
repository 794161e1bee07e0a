"""Stage ``evolve@rN``: one self-evolution round (Table 6) from the previous round's outputs.

``--prev`` is the previous round's folder (``data/fnn`` for round 1, whose samples are the
experience-extraction samples); it must hold ``policy.npz`` and, for rounds after the first,
``samples.parquet`` (the samples that round trained on).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from freemesh.assess.baselines import gmsh_quad_mesh
from freemesh.extraction.policy import MLPPolicy
from freemesh.io.domain_files import load_domain
from freemesh.io.files import write_json, write_parquet
from freemesh.learn.evolve import evolution_domains, evolve_round
from freemesh.pipeline import headline
from freemesh.pipeline.config import load_sections, plain
from freemesh.pipeline.stages.common import stage_main
from freemesh.pipeline.tracking import StageRun

SECTIONS = ("evolve", "extraction", "fnn", "mesher")


@stage_main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--round", type=int, required=True)
    ap.add_argument("--prev", type=Path, required=True)
    ap.add_argument("--samples", type=Path, default=Path("data/samples/samples.parquet"))
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    evolve, extraction, fnn, mesher = load_sections(*SECTIONS)
    logged = dict(zip(SECTIONS, map(plain, (evolve, extraction, fnn, mesher)), strict=True))
    with StageRun(f"evolve@r{args.round}", logged | {"round": args.round}) as run:
        validation = [load_domain(p) for p in evolve.validation_domains]
        # What a size-following mesher makes on each held-out boundary: the validation's
        # reference for whether the policy's elements follow the boundary spacing.
        references = [gmsh_quad_mesh(d, "delquad").n_elements for d in validation]
        prev_samples = args.prev / "samples.parquet"
        samples = pd.read_parquet(prev_samples if prev_samples.exists() else args.samples)
        policy, samples, record = evolve_round(
            MLPPolicy.load(args.prev / "policy.npz"),
            samples,
            evolution_domains(evolve),
            args.round,
            evolve,
            extraction,
            fnn,
            mesher,
            validation=validation,
            reference_counts=references,
        )
        policy.save(args.out / "policy.npz")
        write_parquet(samples, args.out / "samples.parquet")
        write_json(record, args.out / "summary.json")
        write_json(headline.evolve(record), args.out / "metrics.json")
        run.log_metrics({f"evolve/{k}": float(v) for k, v in record.items()}, step=args.round)


if __name__ == "__main__":
    main()
