"""The stages' headline metrics (freemesh.pipeline.headline) and the offline figures
(freemesh.assess.figures), without running the pipeline (tests/test_pipeline.py does)."""

from __future__ import annotations

import json
import re

import pandas as pd
import pytest

from freemesh.assess.evaluation import SEVEN
from freemesh.assess.figures import COUNTS, LEVELS, fig25, table6, write_figures
from freemesh.pipeline import headline

#: The README's headline table drops every column whose name this matches at its start (as
#: dvc exp show --drop does).
DROPPED = re.compile(r".*[./]|Created|domains|final_round")


def _heads() -> dict[str, dict]:
    means = {m: 0.5 for m in SEVEN} | {"elements_per_second": 120.0}
    return {
        "a2c": headline.a2c({"last_return": 1.5, "last_elements_q07": 8.0, "other": 3}),
        "samples": headline.samples(1947),
        "fnn": headline.fnn({"val_type_accuracy": 0.9, "val_loss": 0.1}),
        "evolve": headline.evolve(
            {"total_elements": 10, "valid_elements": 9, "samples": 99, "score": 1.5, "round": 1}
        ),
        "eval": headline.evaluate(means, 3, 2),
        "baselines": headline.baselines(
            {"delquad": {"element_quality": 0.9, "quads": 12.0, "taper": 0.1}}
        ),
    }


def test_the_flat_headline_keys_are_unique_and_survive_the_readmes_filter():
    heads = _heads()
    flat = [k for stage in ("a2c", "samples", "fnn", "eval") for k in heads[stage]]
    assert len(flat) == len(set(flat))  # dvc exp show names a unique key by itself
    assert not [k for k in flat if DROPPED.match(k)]
    assert set(heads["eval"]) == {*headline.EVAL_NAMES.values(), "finished", "elem_per_s", "round"}
    assert set(headline.EVAL_NAMES) == set(SEVEN)


def test_repeated_figures_are_nested_so_the_headline_table_leaves_them_out():
    heads = _heads()
    assert heads["evolve"] == {"evolve": {"elements": 10, "valid": 9, "samples": 99, "score": 1.5}}
    assert heads["baselines"] == {"delquad": {"quality": 0.9, "quads": 12.0}}
    # dvc exp show names a nested figure parent.child: the filter drops it
    assert DROPPED.match("evolve.score") and DROPPED.match("delquad.quality")


def test_every_headline_file_is_small_json():
    for stage, head in _heads().items():
        assert len(json.dumps(head, indent=2)) < 400, stage


def test_an_evaluation_that_finished_nothing_has_only_its_count_and_round():
    assert headline.evaluate(None, 0, 1) == {"finished": 0, "round": 1}


def test_fig25_has_a_legend_axis_titles_and_four_distinct_lines():
    curve = pd.DataFrame(
        {"episode": range(30)}
        | {c: [i % 7 + k for i in range(30)] for k, (c, _, _) in enumerate(LEVELS)}
    )
    ax = fig25(curve, window=10).axes[0]
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == [label for _, label, _ in LEVELS]
    means = [line for line in ax.get_lines() if line.get_label() in legend]
    assert len({line.get_color() for line in means}) == 4
    assert len({line.get_linestyle() for line in means}) == 4  # equal levels still show
    assert ax.get_xlabel() == "A2C episode" and ax.get_ylabel() == "elements per episode"
    assert "running mean over 10 episodes" in ax.get_title()


def test_table6_draws_each_count_per_round_with_its_label():
    rounds = pd.DataFrame(
        {"round": [2, 1], "total_elements": [50, 40], "valid_elements": [45, 30], "samples": [9, 7]}
    )
    fig = table6(rounds)
    assert [a.get_xlabel() for a in fig.axes] == ["self-evolution round"] * 2
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["r1", "r2"]
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == [label for _, label, _ in COUNTS[:2]]


def test_write_figures_leaves_out_a_figure_without_its_data(tmp_path):
    (tmp_path / "data" / "evolve" / "r1").mkdir(parents=True)
    record = {"round": 1, "total_elements": 5, "valid_elements": 4, "samples": 3}
    (tmp_path / "data" / "evolve" / "r1" / "summary.json").write_text(json.dumps(record))
    written, missing = write_figures(tmp_path / "data", tmp_path / "out")
    assert [p.name for p in written] == ["table6_rounds.png"]
    assert written[0].read_bytes().startswith(b"\x89PNG")
    assert len(missing) == 1 and "Fig. 25" in missing[0]


@pytest.mark.parametrize("column", ["elements_q05", "total_elements"])
def test_a_table_of_another_version_is_an_input_error(tmp_path, column):
    from freemesh.errors import InputError

    data = tmp_path / "data"
    (data / "a2c").mkdir(parents=True)
    (data / "eval").mkdir()
    curve = {"episode": [0], **{c: [1] for c, _, _ in LEVELS}}
    rounds = {"round": [1], **{c: [1] for c, _, _ in COUNTS}}
    for table in (curve, rounds):
        table.pop(column, None)
    pd.DataFrame(curve).to_csv(data / "a2c" / "curve.csv", index=False)
    pd.DataFrame(rounds).to_csv(data / "eval" / "rounds.csv", index=False)
    with pytest.raises(InputError, match=column):
        write_figures(data, tmp_path / "out")
