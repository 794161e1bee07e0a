"""Config is data, and tested: every profile composes and validates; bad values are refused."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from freemesh.errors import ConfigError
from freemesh.pipeline.config import (
    SCHEMA,
    compose,
    default_yaml,
    load_params,
    load_sections,
    plain,
    section_class,
    validate,
)

CONF = Path(__file__).resolve().parents[1] / "conf"
ROOT = CONF.parent


@pytest.mark.parametrize("profile", ["default", "quick", "paper"])
def test_every_profile_composes_and_validates(profile):
    raw = compose([f"profile={profile}"], CONF)
    params = validate(raw)
    assert params.profile == profile
    assert len(params.evolve_rounds) == params.evolve.rounds
    assert params.final_round in params.evolve_rounds
    for ref in params.evolve_rounds.values():
        assert ref.prev == "data/fnn" or ref.prev.startswith("data/evolve/r")
    for name in SCHEMA:
        assert isinstance(getattr(params, name), section_class(name))


def test_conf_defaults_are_the_dataclass_defaults():
    """One default per parameter: conf/<section>/default.yaml is written from the schema."""
    for name in SCHEMA:
        text = (CONF / name / "default.yaml").read_text()
        assert text == default_yaml(name), "run python -m freemesh.pipeline.config --write-conf"
        assert yaml.safe_load(text) == plain(section_class(name)())


def test_the_paper_profile_is_the_paper():
    params = validate(compose(["profile=paper"], CONF))
    a2c, mesher, evolve = params.a2c, params.mesher, params.evolve
    # the actor of Fig. 11 over rules 0-2, a learnt log sigma, the authors' T (100 failures in a
    # row) and their closure of the last four-loop with +10 at completion (docs/paper.md)
    assert a2c.rule_head and a2c.rules == (0, 1, 2) and a2c.learn_std and a2c.patience == 100
    assert a2c.auto_close and a2c.closure == "last" and a2c.completion_reward == 10.0
    assert a2c.tolerances.snap == 0.0
    assert params.extraction.rules == (0, 1, 2) and params.fnn.loss == "paper"
    assert (evolve.samples, evolve.warm_start, evolve.search) == ("previous", True, "first")
    assert params.evaluate.select_round == "last" and evolve.rounds == 4
    assert mesher.fallback == "plain" and not mesher.cleanup and len(mesher.ladder) == 1
    assert mesher.smoothing == "laplacian"


def test_the_committed_params_are_the_default_composition():
    committed = yaml.safe_load((ROOT / "params.yaml").read_text())
    assert committed == compose(["profile=default"], CONF)
    assert load_params(ROOT / "params.yaml").profile == "default"


def test_sweep_overrides_compose():
    raw = compose(["extraction.threshold=0.5", "evaluate=d1_d3", "fnn.hidden=[64,64]"], CONF)
    params = validate(raw)
    assert params.extraction.threshold == 0.5 and params.fnn.hidden == (64, 64)
    assert params.evaluate.paper_subset == ("D1", "D2", "D3")
    assert params.evaluate.domains == () and params.evaluate.repeats == 1  # the rest: defaults


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ({"fnn": {"hiden": [1]}}, "fnn.hiden"),
        ({"fnn": {"loss": "mse"}}, "fnn.loss"),
        ({"a2c": {"episodes": "many"}}, "a2c.episodes"),
        ({"evolve": {"search": "random"}}, "evolve.search"),
        ({"evolve": {"a2c_share": 1.5}}, "evolve: a2c_share"),
        ({"mesher": {"tolerances": {"snapp": 0}}}, "mesher.tolerances.snapp"),
        ({"mesher": {"ladder": [{"min_area_fraction": "big"}]}}, r"mesher.ladder\[0\]"),
        ({"a2c": {"rule_head": 1}}, "a2c.rule_head: expected bool"),
        ({"fnn": {"hidden": 64}}, "fnn.hidden: expected a list"),
        ({"fnnn": {}}, "unknown parameter fnnn"),
        (
            {
                "evolve": {"rounds": 2},
                "evolve_rounds": {"r1": {"round": 1, "prev": "data/fnn"}},
                "final_round": "r1",
            },
            "evolve.rounds is 2",
        ),
    ],
)
def test_bad_values_are_rejected_with_the_key(override, match):
    with pytest.raises(ConfigError, match=match) as info:
        validate(override)
    assert "\n" not in str(info.value)


def test_a_stage_loads_only_its_own_sections(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump({"fnn": {"lr": 0.5}, "evolve": {"search": "random"}}))
    (fnn,) = load_sections("fnn", path=path)  # the bad evolve section is not its business
    assert fnn.lr == 0.5 and fnn.hidden == (64, 128, 64, 32, 16)
    with pytest.raises(ConfigError, match=r"evolve\.search"):
        load_sections("evolve", path=path)


def test_reevaluate_needs_finished_jobs(tmp_path):
    from freemesh.pipeline.sweep import reevaluate

    (tmp_path / "0" / "data").mkdir(parents=True)  # a job that never got to a policy
    with pytest.raises(SystemExit, match="no finished jobs"):
        reevaluate(tmp_path)


def _stage(module: str, cwd: Path, *args: str):
    import os
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", f"freemesh.pipeline.stages.{module}", *args],
        cwd=cwd,
        env={**os.environ, "FREEMESH_TRACKING": "0", "PYTHONPATH": str(ROOT / "src")},
        capture_output=True,
        text=True,
        check=False,
    )


def test_a_stage_with_a_bad_parameter_says_so_in_one_line(tmp_path):
    (tmp_path / "params.yaml").write_text(yaml.safe_dump({"fnn": {"hiden": [8]}}))
    proc = _stage("fnn_train", tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: unknown parameter fnn.hiden")


def test_fnn_train_with_no_samples_says_what_to_change(tmp_path):
    import shutil

    import pandas as pd

    from freemesh.learn.experience import COLUMNS

    shutil.copy(ROOT / "params.yaml", tmp_path / "params.yaml")
    pd.DataFrame(columns=COLUMNS).to_parquet(tmp_path / "empty.parquet")
    proc = _stage("fnn_train", tmp_path, "--samples", "empty.parquet")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "error: 0 training sample(s) in empty.parquet: no A2C episode qualified; "
        "lower extraction.threshold or extraction.min_elements"
    ]
    assert not (tmp_path / "data").exists()
