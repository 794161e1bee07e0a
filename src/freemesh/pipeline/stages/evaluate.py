"""Stage ``evaluate``: the chosen policy and both Gmsh baselines side by side; the report.

The policy is the evolution round ``evaluate.select_round`` names (the one ``ship`` takes):
the best by validation score, or the last. Domains: ``evaluate.domains`` (the project's own)
and, when ``evaluate.paper_domains`` is on and the shared benchmarks are present, the paper's
D1-D10 (or ``evaluate.paper_subset``). The mesher's settings are the ``mesher`` section.
The ablation (``evaluate.ablation``) meshes ``evaluate.domains`` again with each non-learned
policy of :mod:`freemesh.extraction.baseline_policies`, the same settings, and reports the
learning gain (positive: the learned policy did better).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from freemesh.assess.evaluation import SEVEN, averages, evaluate_domains
from freemesh.assess.evaluation import ablation as gains
from freemesh.assess.report import write_report
from freemesh.extraction.policy import MLPPolicy
from freemesh.io.files import write_csv, write_json
from freemesh.io.places import shared_dir
from freemesh.pipeline import headline
from freemesh.pipeline.config import load_sections, plain, read_raw
from freemesh.pipeline.rounds import choose_round, read_rounds
from freemesh.pipeline.stages.common import stage_main
from freemesh.pipeline.tracking import StageRun

SUMMARY_KEYS = [
    *SEVEN,
    "quads",
    "triangles",
    "elements_per_second",
    "domains_meshed",
    "all_quad_domains",
]


def rounds_table(rounds: list[tuple[Path, dict]]) -> pd.DataFrame:
    """Table 6: one row per evolution round (elements, valid elements, samples, validation)."""
    return pd.DataFrame([m for _, m in rounds]).sort_values("round").reset_index(drop=True)


@stage_main
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--evolve", type=Path, default=Path("data/evolve"))
    ap.add_argument("--out", type=Path, default=Path("data/eval"))
    args = ap.parse_args()
    cfg, mesher = load_sections("evaluate", "mesher")
    rounds = read_rounds(args.evolve)
    chosen = choose_round(rounds, cfg.select_round)
    policy = MLPPolicy.load(chosen / "policy.npz")
    paths = [Path(p) for p in cfg.domains]
    own = list(paths)  # the ablation's domains: the project's own, not D1-D10
    paper = shared_dir() / "benchmarks" / "paper_domains"
    if cfg.paper_domains and paper.is_dir():
        names = cfg.paper_subset or [f"D{i}" for i in range(1, 11)]
        paths += [paper / f"{n}.json" for n in names]
    # The whole pipeline's settings go with the run, for the sweeps' tables.
    logged = read_raw() | {"evaluate": plain(cfg), "mesher": plain(mesher)}
    with StageRun("evaluate", logged) as run:
        rows, meshes = evaluate_domains(paths, policy, cfg, mesher, keep_meshes=cfg.pictures)
        write_csv(rows, args.out / "rows.csv")
        write_csv(rounds_table(rounds), args.out / "rounds.csv")
        pictures = {}
        if cfg.pictures:
            from freemesh.assess.plot import plot_mesh

            for (domain, method), mesh in meshes.items():
                rel = f"pictures/{domain}_{method}.png"
                plot_mesh(mesh, args.out / rel)
                pictures[f"{domain} {method}"] = rel
        ablation = {}
        if cfg.ablation and own:  # (the D1-D3 sweeps have no domains of their own)
            ablation = gains(own, policy, rows, tuple(cfg.ablation), mesher, cfg.ablation_seed)
        title = f"FreeMesh evaluation ({chosen.name})"
        write_report(rows, args.out / "report.md", title, pictures, ablation)
        avg = averages(rows)
        summary = {"policy_round": chosen.name}
        for method in avg.index:
            summary[method] = {k: float(avg.loc[method, k]) for k in SUMMARY_KEYS}
        if ablation:
            summary["ablation"] = ablation
        write_json(summary, args.out / "summary.json")
        fm = rows[(rows["method"] == "freemesh") & rows["ok"]]
        ours = avg.loc["freemesh"] if "freemesh" in avg.index else None
        number = next(m.get("round", 0) for path, m in rounds if path == chosen)
        head = headline.evaluate(ours, len(fm), number, ablation)
        write_json(head, args.out / "metrics.json")
        per_domain = [*SEVEN, "first_choice_rate", "attempt", "fe_l2_error", "fe_h1_error"]
        run.log_metrics(
            {
                f"eval/{r.domain}/{m}": float(getattr(r, m))
                for r in fm.itertuples()
                for m in per_domain
            }
        )
        means = {"eval/domains_meshed": float(len(fm)), "eval/domains": float(len(paths))}
        if "freemesh" in avg.index:
            means |= {f"eval/mean/{m}": float(avg.loc["freemesh", m]) for m in SEVEN}
            means["eval/elements_per_second"] = float(avg.loc["freemesh", "elements_per_second"])
        run.log_metrics(means)
        run.log_to_pipeline(means)  # what the pipeline runs are compared by
        for method in avg.index:
            if method != "freemesh":
                run.log_metrics(
                    {f"eval/{method}/mean/{m}": float(avg.loc[method, m]) for m in SEVEN}
                )
        for name, a in ablation.items():
            figures = {f"eval/ablation/{name}/finished": float(a["finished"])}
            for key, part in (("mean", "mean"), ("gain", "gain")):
                for m, v in (a[part] or {}).items():
                    figures[f"eval/ablation/{name}/{key}/{m}"] = v
            run.log_metrics(figures)
        run.set_tag("policy_round", chosen.name)
        run.log_artifact(args.out / "report.md")
        for rel in pictures.values():
            run.log_artifact(args.out / rel, "pictures")


if __name__ == "__main__":
    main()
