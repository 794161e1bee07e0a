"""Hydra multirun sweeps of the stages downstream of A2C sampling (Tables 7 and 8).

    python -m freemesh.pipeline.sweep -m extraction.threshold=0.5,0.7,0.8 evaluate=d1_d3
    python -m freemesh.pipeline.sweep -m \\
        'fnn.hidden=[64,64],[256,256],[64,128,64,32,16],[32,64,128,64,32,16]' evaluate=d1_d3

Each job composes ``conf/`` with its overrides (the schema validates it), writes that job's
``params.yaml`` into its own folder under ``multirun/``, and runs ``experience_extraction``,
``fnn_train``, the evolution rounds and ``evaluate`` there as subprocesses, reading the cached
A2C episodes of the main pipeline (``data/a2c/episodes.npz``: run ``dvc repro a2c_sampling``
first) — A2C is not run again. Every stage logs to the same MLflow store, tagged
``dvc_experiment = "sweep: <overrides>"``; ``freemesh report --sweep threshold|arch`` prints
the tables.

``~evolve_rounds evolve.rounds=0`` leaves the evolution rounds out: the FNN trained on the A2C
samples alone is evaluated (as round ``r0``), at a fraction of a full job's cost.

``python -m freemesh.pipeline.sweep --reevaluate multirun/<time>`` runs only ``evaluate``
again in each finished job of a sweep (after a change to the evaluation or the mesher).

The launcher is a config choice (``hydra/launcher``): ``joblib`` (parallel jobs on this
machine, the default here) or, with the ``slurm`` extra installed, ``submitit_slurm``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import hydra
import yaml
from omegaconf import DictConfig, OmegaConf

from freemesh.io.places import repo_root
from freemesh.pipeline.config import validate
from freemesh.pipeline.tracking import ensure_store

STAGES = "freemesh.pipeline.stages"


def run_stage(job_dir: Path, root: Path, overrides: list[str], module: str, *args: str) -> None:
    """One stage in a job's folder; its MLflow runs are tagged ``sweep: <overrides>``."""
    env = dict(
        os.environ,
        DVC_EXP_NAME="sweep: " + (" ".join(overrides) or "(none)"),
        DVC_ROOT=str(root),
        PYTHONPATH=str(root / "src"),
    )
    subprocess.run(
        [sys.executable, "-m", f"{STAGES}.{module}", *args], cwd=job_dir, env=env, check=True
    )


def reevaluate(sweep_dir: Path) -> None:
    """Run only ``evaluate`` again in every finished job of a sweep (after the evaluation or
    the mesher changed); the new runs supersede the old ones in ``freemesh report``."""
    root = repo_root()
    # A job folder is <sweep>/<n>/ with data/evolve/r*/policy.npz below it.
    jobs = sorted({p.parents[3] for p in sweep_dir.glob("*/data/evolve/r*/policy.npz")})
    if not jobs:
        raise SystemExit(f"error: no finished jobs under {sweep_dir}")
    for job in jobs:
        overrides = yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text())
        run_stage(
            job,
            root,
            overrides,
            "evaluate",
            "--evolve",
            "data/evolve",
            "--out",
            "data/eval",
        )
        print(f"{' '.join(overrides)}: re-evaluated")


def run_job(cfg: DictConfig, job_dir: Path, root: Path, overrides: list[str]) -> Path:
    raw = OmegaConf.to_container(cfg, resolve=True)
    raw.pop("hydra", None)
    params = validate(raw)
    job_dir.mkdir(parents=True, exist_ok=True)
    (job_dir / "params.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    episodes = root / "data" / "a2c" / "episodes.npz"
    if not episodes.exists():
        raise SystemExit(f"error: {episodes} is missing: run `dvc repro a2c_sampling` first")
    # Domain paths in params.yaml are relative to the repository root.
    link = job_dir / "domains"
    if not link.exists():
        link.symlink_to(root / "domains")

    def stage(module: str, *args: str) -> None:
        run_stage(job_dir, root, overrides, module, *args)

    stage("experience_extraction", "--episodes", str(episodes), "--out", "data/samples")
    stage("fnn_train", "--samples", "data/samples/samples.parquet", "--out", "data/fnn")
    for name, ref in params.evolve_rounds.items():
        stage(
            "evolve",
            "--round",
            str(ref.round),
            "--prev",
            ref.prev,
            "--samples",
            "data/samples/samples.parquet",
            "--out",
            f"data/evolve/{name}",
        )
    if not params.evolve_rounds:
        # No evolution (`~evolve_rounds evolve.rounds=0`): the FNN trained on the A2C samples
        # alone is evaluated, as round 0.
        r0 = job_dir / "data" / "evolve" / "r0"
        r0.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(job_dir / "data" / "fnn" / "policy.npz", r0 / "policy.npz")
        fnn = json.loads((job_dir / "data" / "fnn" / "summary.json").read_text())
        (r0 / "summary.json").write_text(json.dumps({"round": 0, **fnn}, indent=2))
    stage("evaluate", "--evolve", "data/evolve", "--out", "data/eval")
    return job_dir / "data" / "eval" / "metrics.json"


@hydra.main(config_path=None, config_name="config", version_base=None)
def main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig

    hc = HydraConfig.get()
    root = repo_root()
    overrides = list(hc.overrides.task)
    out = run_job(cfg, Path(hc.runtime.output_dir), root, overrides)
    print(f"{' '.join(overrides)}: {out}")


def cli() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--reevaluate":
        reevaluate(Path(sys.argv[2]))
        return
    root = repo_root()
    ensure_store()  # one process creates the store before parallel jobs race to
    conf = str(root / "conf")
    extra = (
        ["hydra/launcher=joblib"]
        if "-m" in sys.argv and not any(a.startswith("hydra/launcher=") for a in sys.argv)
        else []
    )
    if not any(a.startswith("hydra.sweep.dir=") for a in sys.argv):
        # One folder per sweep, so that a second sweep never reuses the first one's jobs.
        extra.append(f"hydra.sweep.dir={root / 'multirun'}/${{now:%Y-%m-%d_%H-%M-%S}}")
    sys.argv = [sys.argv[0], f"--config-dir={conf}", *sys.argv[1:], *extra]
    main()


if __name__ == "__main__":
    cli()
