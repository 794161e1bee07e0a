"""The evaluation report: the paper's Tables 9, 10 and 12 beside ours, and the sweeps.

``write_report`` turns :func:`freemesh.assess.evaluation.evaluate_domains` rows into Markdown
(the sweeps' Tables 7 and 8 are :mod:`freemesh.pipeline.sweep_tables`).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from freemesh.assess.evaluation import HIGHER_IS_BETTER, SEVEN, averages
from freemesh.io.files import write_text

PAPER_TABLE12 = {  # Table 12 (also in shared/benchmarks/paper_tables/table12_average_metrics.csv)
    "freemesh": {
        "singularity": 62.8,
        "element_quality": 0.84,
        "min_angle_dev": 11.4,
        "max_angle_dev": 12.2,
        "scaled_jacobian": 0.96,
        "stretch": 0.86,
        "taper": 0.07,
    },
    "gmsh-blossom": {
        "singularity": 215.2,
        "element_quality": 0.78,
        "min_angle_dev": 14.96,
        "max_angle_dev": 17.7,
        "scaled_jacobian": 0.84,
        "stretch": 0.82,
        "taper": 0.13,
    },
    "gmsh-delquad": {
        "singularity": 120.9,
        "element_quality": 0.84,
        "min_angle_dev": 12.16,
        "max_angle_dev": 13.5,
        "scaled_jacobian": 0.95,
        "stretch": 0.86,
        "taper": 0.09,
    },
}
PAPER_TABLE9_FNN = 28.73  # elements per second, the paper's FNN, averaged over D1-D10


def _md(frame: pd.DataFrame, digits: int = 3) -> str:
    cols = [str(c) for c in frame.columns]
    lines = [
        "| " + " | ".join([frame.index.name or "", *cols]) + " |",
        "|" + "---|" * (len(cols) + 1),
    ]
    for idx, row in frame.iterrows():
        cells = [f"{v:.{digits}f}" if isinstance(v, float) else str(v) for v in row.tolist()]
        lines.append("| " + " | ".join([str(idx), *cells]) + " |")
    return "\n".join(lines)


#: (method, column label) of the FE table: FreeMesh beside DelQuad on the given boundary, and
#: the all-quad pair on the boundary split in two.
FE_COLUMNS = (
    ("freemesh", "FreeMesh"),
    ("gmsh-delquad", "DelQuad"),
    ("freemesh-x2", "FreeMesh x2"),
    ("gmsh-fullquad", "Gmsh all-quad"),
)


def fe_section(ok: pd.DataFrame) -> list[str]:
    """The report's solution-accuracy section: per domain the nodes and relative H1 error of
    each method of :data:`FE_COLUMNS` (blank: triangles, or not run), their means over the
    domains where both of a pair have a figure, and the pair's H1 ratio."""
    have = [(m, label) for m, label in FE_COLUMNS if m in set(ok["method"])]
    table = pd.DataFrame(index=sorted(ok["domain"].unique()))
    for m, label in have:
        sub = ok[ok["method"] == m].set_index("domain")
        table[f"{label} nodes"] = sub["fe_nodes"]
        table[f"{label} H1"] = sub["fe_h1_error"]
    lines = [
        "## Solution accuracy: relative H1 error of a Poisson solve (bilinear quads)",
        "",
        "`freemesh.assess.fe_accuracy`; lower is better, and it falls with the node count "
        "(about as nodes^-1/2). DelQuad is blank where it leaves triangles; the all-quad pair "
        "meshes the boundary split in two (Gmsh: DelQuad subdivided, the same boundary nodes).",
        "",
        _md(table, 4),
        "",
    ]
    labels = {label for _, label in have}
    pairs = [(FE_COLUMNS[i][1], FE_COLUMNS[i + 1][1]) for i in (0, 2)]
    for la, lb in pairs:
        if not {la, lb} <= labels:
            continue
        both = table[[f"{la} H1", f"{lb} H1"]].dropna().index
        if not len(both):
            continue
        fa, fb = table.loc[both, f"{la} H1"].mean(), table.loc[both, f"{lb} H1"].mean()
        na, nb = table.loc[both, f"{la} nodes"].mean(), table.loc[both, f"{lb} nodes"].mean()
        lines.append(
            f"- {la} against {lb} on the {len(both)} domains both solved: mean H1 {fa:.4g} "
            f"against {fb:.4g} (ratio {fa / fb:.3f}), mean nodes {na:.0f} against {nb:.0f}."
        )
    return [*lines, ""]


#: What each non-learned policy of the ablation is (:mod:`freemesh.extraction.baseline_policies`).
ABLATION_POLICIES = {
    "constant": "always rule 3 at (1, 1): a unit square on P0-Pr1 (zero weights, a fixed bias)",
    "geometric": "the hand-written rule (GeometricPolicy)",
    "random": "the same network with seeded normal weights of the trained layers' spread",
}


def ablation_section(ablation: dict[str, dict]) -> list[str]:
    """The report's ablation section: per non-learned policy
    (:func:`freemesh.assess.evaluation.learning_gain`), the domains it finished beside the
    learned policy's, and the seven means of both over the domains both finished with the
    learning gain."""
    lines = [
        "## Ablation: the learned policy against non-learned ones",
        "",
        "The project's own domains (`evaluate.domains`) meshed by each non-learned policy with "
        "the same mesher settings (ladder, clean-up). Gain = learned minus baseline where higher "
        "is better, baseline minus learned where lower is better: **positive means learning "
        "helps**. Means over the domains both finished.",
        "",
    ]
    for name, a in ablation.items():
        lines += [
            f"### {name}: {ABLATION_POLICIES.get(name, name)}",
            "",
            f"Finished {a['finished']} of {a['domains']} domains (the learned policy: "
            f"{a['shipped_finished']}); both: {a['both']}.",
            "",
        ]
        if a["gain"] is None:
            lines += ["No domain finished by both: no means to compare.", ""]
            continue
        table = pd.DataFrame(
            {
                "learned": pd.Series(a["shipped_mean"]),
                name: pd.Series(a["mean"]),
                "gain": pd.Series(a["gain"]),
            }
        )
        table.index = [
            f"{m} ({'higher' if HIGHER_IS_BETTER[m] else 'lower'} is better)" for m in table.index
        ]
        table.index.name = "metric"
        lines += [_md(table), ""]
    return lines


def write_report(
    rows: pd.DataFrame,
    path: Path,
    title: str = "FreeMesh evaluation",
    pictures: dict[str, str] | None = None,
    ablation: dict[str, dict] | None = None,
) -> str:
    """Markdown with the Table 10, 12 and 9 analogues (and the ablation's section, when
    given); returns the text and writes ``path``."""
    ok = rows[rows["ok"]]
    out = [f"# {title}", ""]
    failed = rows[~rows["ok"]]
    out.append(
        f"Domains: {rows['domain'].nunique()}; methods: "
        f"{', '.join(sorted(rows['method'].unique()))}."
    )
    if len(failed):
        out += [
            "",
            "Failed:",
            *[f"- {r.domain} / {r.method}: {r.error}" for r in failed.itertuples()],
        ]
    out += ["", "## Table 10 analogue: the seven metrics per domain", ""]
    for metric in SEVEN:
        pivot = ok.pivot(index="domain", columns="method", values=metric)
        pivot.index.name = metric + (
            " (higher is better)" if HIGHER_IS_BETTER[metric] else " (lower is better)"
        )
        out += [_md(pivot), ""]
    avg = averages(rows)
    out += ["## Table 12 analogue: averages", ""]
    t12 = avg[SEVEN].T
    for method, values in PAPER_TABLE12.items():
        t12[f"paper {method}"] = pd.Series(values)
    t12.index.name = "metric"
    out += [
        _md(t12),
        "",
        "Stretch is Verdict's (`sqrt(2)` shortest edge / longest diagonal): higher is "
        "better, although the paper's tables mark it the other way.",
        "",
    ]
    out += ["## Table 9 analogue: meshing speed (elements per second)", ""]
    speed = ok.pivot(index="domain", columns="method", values="elements_per_second")
    speed.index.name = "domain"
    out += [_md(speed, 0), ""]
    if "freemesh" in speed and "gmsh-delquad" in speed:
        fm, gd = float(speed["freemesh"].mean()), float(speed["gmsh-delquad"].mean())
        out.append(
            f"Average: FreeMesh {fm:.0f}, Gmsh DelQuad {gd:.0f} (ratio {fm / gd:.2f}); "
            f"the paper's FNN: {PAPER_TABLE9_FNN} elements per second."
        )
    counts = avg[["domains_meshed", "all_quad_domains", "coverage"]]
    counts.index.name = "method"
    out += [
        "",
        "## Completeness",
        "",
        "Domains meshed, all-quad, and the share of each domain's area the elements cover "
        "(`freemesh-partial`: what FreeMesh made on the domains it did not finish).",
        "",
        _md(counts, 2),
        "",
    ]
    policy = ok[ok["method"] == "freemesh"].set_index("domain")[["first_choice_rate", "attempt"]]
    if len(policy):
        policy.index.name = "domain"
        out += [
            "## The policy: share of steps that took its first proposal; the rung that finished",
            "",
            _md(policy, 2),
            "",
        ]
    if "fe_h1_error" in ok and ok["fe_h1_error"].notna().any():
        out += fe_section(ok)
    if ablation:
        out += ablation_section(ablation)
    if pictures:
        out += ["## Meshes", ""]
        out += [f"![{name}]({rel})" for name, rel in sorted(pictures.items())]
    text = "\n".join(out) + "\n"
    write_text(text, path)
    return text
