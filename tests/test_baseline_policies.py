"""The ablation's non-learned policies and the evaluation's ablation rows, gain and section."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from shapes import grid_rectangle

from freemesh.assess.evaluation import (
    SEVEN,
    EvalConfig,
    ablation_rows,
    evaluate_domains,
    learning_gain,
)
from freemesh.assess.evaluation import ablation as evaluation_ablation
from freemesh.assess.report import write_report
from freemesh.extraction.baseline_policies import (
    BASELINE_POLICIES,
    baseline_policy,
    constant_policy,
    random_policy,
)
from freemesh.extraction.policy import GeometricPolicy, MLPPolicy, load_shipped_policy
from freemesh.extraction.rules import Rule
from freemesh.pipeline import headline

SHIPPED = load_shipped_policy()
STATES = np.random.default_rng(7).normal(size=(20, 16)) * 3.0


def _regress_like() -> MLPPolicy:
    rng = np.random.default_rng(1)
    weights = (rng.normal(size=(16, 8)), rng.normal(size=(8, 3)))
    biases = (rng.normal(size=8), rng.normal(size=3))
    return MLPPolicy(weights, biases, "regress", np.zeros(16), np.ones(16))


@pytest.mark.parametrize("like", [SHIPPED, _regress_like()], ids=["classify", "regress"])
def test_the_constant_policy_proposes_a_unit_square_on_p0_pr1(like: MLPPolicy):
    c = constant_policy(like)
    # By hand: every weight 0, so every hidden unit is ReLU(0 + 0) = 0 and the output is the
    # last bias — classify: logits (0, 0, 0, 1) then the point (1, 1); regress: (3, 1, 1).
    want = [0, 0, 0, 1, 1, 1] if like.head == "classify" else [3, 1, 1]
    assert c.biases[-1].tolist() == want
    assert [w.shape for w in c.weights] == [w.shape for w in like.weights]
    assert all(not w.any() for w in c.weights)
    for s in STATES:
        ranking, point = c.rule_ranking(s)  # the compiled forward pass (one state)
        assert ranking[0] is Rule.ADD_TWO and point.tolist() == [1.0, 1.0]
    assert np.array_equal(c.forward(STATES), np.tile(want, (len(STATES), 1)))  # numpy batch


def test_the_constant_policy_is_a_policy_file_of_the_shipped_format(tmp_path):
    c = constant_policy(SHIPPED)
    c.save(tmp_path / "constant.npz")
    back = MLPPolicy.load(tmp_path / "constant.npz")
    assert back.head == SHIPPED.head and back.meta["baseline"] == "constant"
    order, point = back.rule_order(STATES[0])
    assert order[0] == 3 and point.tolist() == [1.0, 1.0]


def test_the_random_policy_is_seeded_and_shaped_like_the_given_one():
    a, b, other = random_policy(SHIPPED, 5), random_policy(SHIPPED, 5), random_policy(SHIPPED, 6)
    for x, y in zip(a.weights + a.biases, b.weights + b.biases, strict=True):
        assert np.array_equal(x, y)
    assert not np.array_equal(a.weights[0], other.weights[0])
    assert np.array_equal(a.forward(STATES), b.forward(STATES))
    for w, like in zip(a.weights, SHIPPED.weights, strict=True):
        assert w.shape == like.shape
        assert 0.8 < np.std(w) / np.std(like) < 1.2  # each layer the trained layer's spread
    assert np.array_equal(a.mean, SHIPPED.mean) and a.head == SHIPPED.head


def test_baseline_policy_by_name():
    assert isinstance(baseline_policy("geometric", SHIPPED), GeometricPolicy)
    assert baseline_policy("constant", SHIPPED).meta["baseline"] == "constant"
    assert baseline_policy("random", SHIPPED, 3).meta == {"baseline": "random", "seed": 3}
    with pytest.raises(ValueError, match="unknown baseline policy"):
        baseline_policy("oracle", SHIPPED)


def test_the_learning_gain_is_positive_when_the_learned_policy_is_better():
    good = {m: 1.0 for m in SEVEN}
    worse = {m: (2.0 if m in ("singularity", "min_angle_dev") else 0.5) for m in SEVEN}
    # "b" is finished by the learned policy only: counted, not compared.
    frame = pd.DataFrame(
        [
            {"domain": "a", "ok": True, **good},
            {"domain": "b", "ok": True, **{m: 9.0 for m in SEVEN}},
        ]
    )
    base = pd.DataFrame([{"domain": "a", "ok": True, **worse}, {"domain": "b", "ok": False}])
    g = learning_gain(frame, base)
    assert (g["domains"], g["finished"], g["shipped_finished"], g["both"]) == (2, 1, 2, 1)
    assert g["gain"]["singularity"] == 1.0  # 2 irregular against 1: learning helps by 1
    assert g["gain"]["element_quality"] == 0.5  # 1.0 against 0.5
    assert g["shipped_mean"] == good  # the learned policy's means over the domains both did
    nothing = learning_gain(frame, pd.DataFrame([{"domain": "a", "ok": False}]))
    assert nothing["gain"] is None and nothing["finished"] == 0


def test_the_evaluations_ablation_rows_on_a_small_domain(tmp_path):
    path = tmp_path / "rect.json"
    path.write_text(json.dumps(grid_rectangle(6, 4).tolist()))
    cfg = EvalConfig(baselines=(), gmsh_same_boundary=False, fe_accuracy=False, fe_pair=False)
    rows, _ = evaluate_domains([path], SHIPPED, cfg)
    base = ablation_rows([path], SHIPPED, BASELINE_POLICIES, seed=cfg.ablation_seed)
    assert list(base["method"]) == list(BASELINE_POLICIES) and set(base["domain"]) == {"rect"}
    assert base["ok"].all() and base["all_quad"].all() and base["boundary_nodes_kept"].all()
    assert set(SEVEN) <= set(base.columns)
    again = ablation_rows([path], SHIPPED, ("random",), seed=cfg.ablation_seed)
    assert again.iloc[0]["quads"] == base.iloc[2]["quads"]  # seeded: the same mesh
    shipped = rows[rows["method"] == "freemesh"]
    ablation = {n: learning_gain(shipped, base[base["method"] == n]) for n in BASELINE_POLICIES}
    # the evaluation's one call gives the same
    assert evaluation_ablation([path], SHIPPED, rows, BASELINE_POLICIES) == ablation
    for a in ablation.values():
        assert a["both"] == 1 and set(a["gain"]) == set(SEVEN)
    text = write_report(rows, tmp_path / "report.md", ablation=ablation)
    assert "## Ablation: the learned policy against non-learned ones" in text
    assert "positive means learning helps" in text
    for name in BASELINE_POLICIES:
        assert f"### {name}:" in text
    head = headline.evaluate(None, 1, 1, ablation)
    assert set(head["ablation"]) == set(BASELINE_POLICIES)
    assert set(head["ablation"]["random"]) == {"singularity", "quality"}
    assert head["ablation"]["random"]["quality"] == ablation["random"]["gain"]["element_quality"]
    assert len(json.dumps(head, indent=2)) < 400
