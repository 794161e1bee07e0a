"""End to end: the quick profile of the DVC pipeline in a temporary copy of the repository.

The copy holds the files git tracks and those it would (the working-tree versions, untracked
files that are not ignored), is made a git repository of its own — a fresh clone — and runs
the README's experiments as a user would, exactly the commands the README shows
(tests/doc_blocks.py): two quick experiments with ``dvc exp run --temp`` (the workspace keeps
its parameters, so a plain ``dvc repro`` stays the default pipeline), their comparison, then
``dvc exp apply quick`` and ``freemesh plots``. Every stage runs, writes its outputs, logs to
the copy's own ``mlflow.db``; afterwards nothing is stale, ``dvc exp show`` reads every
metrics file of the experiment from its commit, and its headline table fits a 200-column
terminal.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from doc_blocks import experiment_commands

from freemesh.assess.evaluation import SEVEN
from freemesh.pipeline.headline import EVAL_NAMES

HEADLINE_EVAL = set(EVAL_NAMES.values())

ROOT = Path(__file__).resolve().parents[1]
STAGES = {
    "a2c_sampling",
    "experience_extraction",
    "fnn_train",
    "evolve@r1",
    "evaluate",
    "baselines",
}

#: The README's comparison table: the experiments' headline figures, one row each (every
#: parameter and dependency has a "." or "/" in its name; freemesh.pipeline.headline).
HEADLINE_VIEW = "dvc exp show --drop '.*[./]|Created|domains|final_round'"

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def _run(cmd: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=False)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("pipeline")
    repo = base / "main"
    listed = ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"]
    tracked = subprocess.run(
        listed, cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split("\0")
    for rel in filter(None, tracked):
        src = ROOT / rel
        if src.is_file():
            dest = repo / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MLFLOW_TRACKING", "DVC_"))}
    env |= {
        "GIT_AUTHOR_NAME": "t",
        "GIT_AUTHOR_EMAIL": "t@t",
        "GIT_COMMITTER_NAME": "t",
        "GIT_COMMITTER_EMAIL": "t@t",
        "DVC_NO_ANALYTICS": "1",
        "MLFLOW_DISABLE_TELEMETRY": "true",
        "MPLBACKEND": "Agg",
        # The stages import the copy's own code, not the installed package.
        "PYTHONPATH": str(repo / "src"),
        "PATH": str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""),
    }
    for cmd in (["git", "init", "-q"], ["git", "add", "-A"], ["git", "commit", "-qm", "copy"]):
        assert _run(cmd, repo, env).returncode == 0
    dvc = [sys.executable, "-m", "dvc"]
    # The README's experiments, exactly as it shows them, in its order.
    shown: dict[str, str] = {}
    for cmd in experiment_commands():
        words = shlex.split(cmd)
        argv = [*dvc, *words[1:]] if words[0] == "dvc" else words
        proc = _run(argv, repo, env | {"COLUMNS": "200"})
        assert proc.returncode == 0, cmd + "\n" + proc.stdout[-3000:] + proc.stderr[-3000:]
        shown[cmd] = proc.stdout
        if words[:3] == ["dvc", "exp", "run"]:
            # It ran in a temporary copy: the workspace still holds the default profile.
            (repo / "profile_after_exp.txt").write_text(
                yaml.safe_load((repo / "params.yaml").read_text())["profile"]
            )
    (repo / "readme_outputs.json").write_text(json.dumps(shown))
    for name, cmd in {
        "exp_show.json": ["exp", "show", "--json"],
        "plots.json": ["plots", "show", "--json"],
    }.items():
        shown = _run([*dvc, *cmd], repo, env | {"COLUMNS": "200"})
        assert shown.returncode == 0, shown.stderr[-3000:]
        (repo / name).write_text(shown.stdout)
    status = _run([*dvc, "status"], repo, env)
    assert status.returncode == 0, status.stderr
    (repo / "dvc_status.txt").write_text(status.stdout)
    # What a change of fnn.hidden would re-run (params.yaml restored afterwards).
    params_file = repo / "params.yaml"
    original = params_file.read_text()
    params = yaml.safe_load(original)
    params["fnn"]["hidden"] = [8, 8]
    params_file.write_text(yaml.safe_dump(params, sort_keys=False))
    stale = _run([sys.executable, "-m", "dvc", "status", "--json"], repo, env)
    params_file.write_text(original)
    assert stale.returncode == 0, stale.stderr
    (repo / "dvc_stale.json").write_text(stale.stdout)
    return repo


def test_every_stage_wrote_its_outputs(quick_run: Path):
    data = quick_run / "data"
    params = yaml.safe_load((quick_run / "params.yaml").read_text())
    assert params["profile"] == "quick"
    with np.load(data / "a2c" / "episodes.npz") as eps:
        assert len(eps.files) > 0
    curve = pd.read_csv(data / "a2c" / "curve.csv")
    assert len(curve) == params["a2c"]["episodes"]
    samples = pd.read_parquet(data / "samples" / "samples.parquet")
    assert len(samples) > 0 and samples.notna().all().all()
    assert (data / "fnn" / "policy.npz").exists()
    r1 = json.loads((data / "evolve" / "r1" / "summary.json").read_text())
    assert r1["round"] == 1 and r1["total_elements"] > 0 and r1["samples"] > 0
    ev = json.loads((data / "eval" / "summary.json").read_text())
    assert ev["policy_round"] == "r1"
    assert set(SEVEN) <= set(ev["freemesh"]) and set(SEVEN) <= set(ev["gmsh-delquad"])
    rounds = pd.read_csv(data / "eval" / "rounds.csv")  # Table 6
    assert list(rounds["round"]) == [1] and rounds.loc[0, "samples"] == r1["samples"]
    report = (data / "eval" / "report.md").read_text()
    for table in ("Table 10", "Table 12", "Table 9"):
        assert f"## {table} analogue" in report
    # The ablation: the quick profile's one domain meshed by each non-learned policy too.
    assert "## Ablation: the learned policy against non-learned ones" in report
    assert "positive means learning helps" in report
    for name in ("constant", "geometric", "random"):
        assert f"### {name}:" in report and f"| {name} | gain |" in report, name
        a = ev["ablation"][name]
        assert a["domains"] == 1 and a["shipped_finished"] == 1
        assert set(a["gain"] or SEVEN) == set(SEVEN)
    assert json.loads((data / "baselines" / "per_domain.json").read_text())


def test_the_workspace_keeps_its_profile_while_an_experiment_runs(quick_run: Path):
    # So that a later plain `dvc repro` runs the default pipeline, not the experiment's.
    assert (quick_run / "profile_after_exp.txt").read_text() == "default"


def test_each_stage_heads_its_metrics_with_a_few_figures(quick_run: Path):
    data = quick_run / "data"
    heads = {
        "a2c": {"return", "q07"},
        "samples": {"samples"},
        "fnn": {"accuracy"},
        "evolve/r1": {"evolve"},
        "eval": {*HEADLINE_EVAL, "finished", "elem_per_s", "round", "ablation"},
        "baselines": {"blossom", "delquad"},
    }
    for folder, keys in heads.items():
        text = (data / folder / "metrics.json").read_text()
        # a few figures: the quick run's are 22-290 bytes, the evaluation's with the
        # ablation's gains (two a policy, nested) about 600
        assert len(text) < (800 if folder == "eval" else 400), folder
        head = json.loads(text)
        assert set(head) == keys, folder
        assert (data / folder / "summary.json").is_file(), folder  # the rest of the figures
    r1 = json.loads((data / "evolve" / "r1" / "metrics.json").read_text())["evolve"]
    assert set(r1) == {"elements", "valid", "samples", "score"}
    summary = json.loads((data / "eval" / "summary.json").read_text())
    head = json.loads((data / "eval" / "metrics.json").read_text())
    assert head["quality"] == summary["freemesh"]["element_quality"]
    assert head["round"] == 1 and head["finished"] == summary["freemesh"]["domains_meshed"]
    for name, gains in head["ablation"].items():
        gain = summary["ablation"][name]["gain"]
        assert gains == ({"singularity": gain["singularity"], "quality": gain["element_quality"]}
                         if gain else {}), name  # fmt: skip


def test_exp_show_reads_every_metrics_file_of_the_experiment(quick_run: Path):
    shown = json.loads((quick_run / "exp_show.json").read_text())
    revs = [r for b in shown for e in b.get("experiments") or [] for r in e["revs"]]
    (exp,) = [r for r in revs if r.get("name") == "quick"]
    workspace = next(b for b in shown if b["rev"] == "workspace")
    for row in (exp, workspace):
        metrics = row["data"]["metrics"]
        # a2c, samples, fnn, evolve/r1, eval, baselines: the quick profile has one round
        assert len(metrics) == 6
        errors = {f: m["error"] for f, m in metrics.items() if m.get("error")}
        assert not errors, errors
        assert all(m["data"] for m in metrics.values())


def _readme_output(quick_run: Path, cmd: str) -> str:
    return json.loads((quick_run / "readme_outputs.json").read_text())[cmd]


def test_the_headline_table_fits_a_200_column_terminal(quick_run: Path):
    lines = _readme_output(quick_run, HEADLINE_VIEW).splitlines()
    assert max(len(line) for line in lines) <= 200, "\n".join(lines)
    header = next(line for line in lines if "Experiment" in line).split()
    assert header[0] == "Experiment" and "quick" in "\n".join(lines)
    assert "!" not in "\n".join(lines[1:]), "a metrics file could not be read"
    assert {"return", "q07", "samples", "accuracy", *HEADLINE_EVAL, "finished"} <= set(header)
    assert not [h for h in header if "." in h or "/" in h]  # no parameter, no dependency


def test_the_readmes_diff_names_the_changed_parameter_and_the_figures(quick_run: Path):
    diff = next(v for k, v in json.loads((quick_run / "readme_outputs.json").read_text()).items()
                if k.startswith("dvc exp diff"))  # fmt: skip
    assert "fnn.hidden" in diff and "accuracy" in diff and "quality" in diff
    assert max(len(line) for line in diff.splitlines()) <= 200


def test_dvc_declares_only_the_two_plots_with_their_titles(quick_run: Path):
    plots = json.loads((quick_run / "plots.json").read_text())["data"]
    assert set(plots) == {"fig25_a2c_elements", "table6_rounds"}
    (fig25,) = plots["fig25_a2c_elements"]
    assert fig25["content"]["title"]["text"].startswith("Fig. 25")
    assert fig25["content"]["encoding"]["x"]["title"] == "A2C episode"


def test_freemesh_plots_draws_fig25_and_table6_from_the_quick_run(quick_run: Path, tmp_path):
    from freemesh.assess.figures import LEVELS, fig25, table6
    from freemesh.cli import main

    out = tmp_path / "plots"
    assert main(["plots", "--data", str(quick_run / "data"), "-o", str(out)]) == 0
    for name in ("fig25_a2c_elements.png", "table6_rounds.png"):
        assert (out / name).read_bytes().startswith(b"\x89PNG"), name
    curve = pd.read_csv(quick_run / "data" / "a2c" / "curve.csv")
    ax = fig25(curve, window=100).axes[0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == [label for _, label, _ in LEVELS]
    means = [line for line in ax.get_lines() if line.get_label() in legend]
    assert len({line.get_color() for line in means}) == 4  # four colours, one per level
    assert ax.get_xlabel() == "A2C episode" and ax.get_ylabel() == "elements per episode"
    assert "running mean over 60 episodes" in ax.get_title()  # all of the quick profile's 60
    rounds = pd.read_csv(quick_run / "data" / "eval" / "rounds.csv")
    assert [a.get_xlabel() for a in table6(rounds).axes] == ["self-evolution round"] * 2
    assert main(["plots", "--data", str(tmp_path / "none"), "-o", str(out)]) == 2


def test_nothing_is_stale_afterwards(quick_run: Path):
    text = (quick_run / "dvc_status.txt").read_text()
    assert "up to date" in text, text


def test_a_change_of_fnn_hidden_leaves_a2c_cached(quick_run: Path):
    stale = set(json.loads((quick_run / "dvc_stale.json").read_text()))
    assert "fnn_train" in stale and "a2c_sampling" not in stale
    assert "experience_extraction" not in stale


def test_mlflow_holds_the_runs_and_series(quick_run: Path):
    db = quick_run / "mlflow.db"
    assert db.exists()
    con = sqlite3.connect(db)
    try:
        runs = dict(
            con.execute(
                "select r.run_uuid, t.value from runs r join tags t on t.run_uuid = r.run_uuid "
                "where t.key = 'stage'"
            ).fetchall()
        )
        pipelines = {v for (v,) in con.execute("select value from tags where key = 'pipeline'")}
        status = {s for (s,) in con.execute("select status from runs")}

        def steps(key: str) -> int:
            return con.execute("select count(*) from metrics where key = ?", (key,)).fetchone()[0]

        n_episodes = yaml.safe_load((quick_run / "params.yaml").read_text())["a2c"]["episodes"]
        assert STAGES <= set(runs.values())
        # one pipeline tag links the stages of one run: the README's two experiments
        assert len(pipelines - {""}) == 2
        assert status == {"FINISHED"}
        assert steps("a2c/return") == n_episodes
        assert steps("a2c/elements_q07") == n_episodes
        assert steps("extraction/samples") == 1
        assert steps("extraction/samples_per_element") == 1
        assert steps("fnn/loss") >= 1
        # the second experiment restores A2C and extraction from DVC's run cache (not
        # logged again) and runs the rest
        for key in ("total_elements", "valid_elements", "samples"):
            assert steps(f"evolve/{key}") == 2
        for m in SEVEN:  # on each evaluate run and on its pipeline run
            assert steps(f"eval/mean/{m}") == 4, m
        assert steps("eval/elements_per_second") == 4  # two experiments
        for name in ("constant", "geometric", "random"):  # the ablation, on each evaluate run
            assert steps(f"eval/ablation/{name}/finished") == 2, name
            assert steps(f"eval/ablation/{name}/mean/element_quality") <= 2, name
        # every stage nested under its experiment's pipeline run, which holds all parameters
        parents = [
            p
            for (p,) in con.execute(
                "select run_uuid from tags where key = 'kind' and value = 'pipeline'"
            )
        ]
        assert len(parents) == 2
        nested = set()
        for parent in parents:
            children = {
                r
                for (r,) in con.execute(
                    "select run_uuid from tags where key = 'mlflow.parentRunId' and value = ?",
                    (parent,),
                )
            }
            nested |= children
            params = {
                k for (k,) in con.execute("select key from params where run_uuid = ?", (parent,))
            }
            assert {"a2c.episodes", "fnn.hidden", "evolve.rounds", "mesher.fallback"} <= params
            # The pipeline run lasts from its first stage's start to its last stage's end.
            ((start, end),) = con.execute(
                "select start_time, end_time from runs where run_uuid = ?", (parent,)
            ).fetchall()
            ((first, last),) = con.execute(
                "select min(start_time), max(end_time) from runs where run_uuid in "
                f"({','.join('?' * len(children))})",
                sorted(children),
            ).fetchall()
            assert start <= first and end >= last and end - start > 10_000  # ms
        assert nested == set(runs)
        # A few evaluation meshes as pictures per experiment, beside the store (not in DVC's
        # temporary copy).
        pictures = list((quick_run / "mlruns").rglob("pictures/*.png"))
        assert 4 <= len(pictures) <= 16, pictures
    finally:
        con.close()
