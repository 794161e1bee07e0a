"""FNN training (eq. 20-21), its numpy export, and the policy file."""

from __future__ import annotations

import numpy as np
import pytest
from test_experience import grid_mesh

from freemesh.errors import PolicyError
from freemesh.extraction.policy import GeometricPolicy, MLPPolicy
from freemesh.extraction.rules import Rule
from freemesh.extraction.state import STATE_COLUMNS
from freemesh.learn import dense
from freemesh.learn.experience import ExtractionConfig, extract_samples
from freemesh.learn.fnn import (
    FNNConfig,
    build_network,
    export,
    network_from,
    split_by_element,
    train_fnn,
)


@pytest.fixture(scope="module")
def samples():
    nodes, quads = grid_mesh(5, 5)
    return extract_samples(nodes, quads, ExtractionConfig(min_elements=5, second_ring_draws=1))


SMALL = FNNConfig(hidden=(32, 16), max_epochs=40, patience=5, batch_size=256, threads=1)


def test_training_learns_the_grid_and_is_deterministic(samples):
    policy, history = train_fnn(samples, SMALL)
    assert policy.meta["val_type_accuracy"] > 0.9
    assert policy.meta["val_point_rmse"] < 0.2
    assert history[0]["val_loss"] > history[policy.meta["best_epoch"]]["val_loss"]
    again, _ = train_fnn(samples, SMALL)
    for a, b in zip(policy.weights, again.weights, strict=True):
        np.testing.assert_array_equal(a, b)


def test_paper_loss_regresses_the_type(samples):
    policy, _ = train_fnn(
        samples, FNNConfig(hidden=(32, 16), loss="paper", max_epochs=30, patience=5, threads=1)
    )
    assert policy.head == "regress"
    rule, point = policy.predict(samples[STATE_COLUMNS].to_numpy()[0])
    assert isinstance(rule, Rule) and point.shape == (2,)


def test_held_out_split_keeps_elements_whole(samples):
    held = split_by_element(samples, 0.2, seed=0)
    groups = samples["source"].astype(str) + "#" + samples["element"].astype(str)
    for g in set(groups):
        assert len(set(held[(groups == g).to_numpy()])) == 1
    assert 0 < held.mean() < 0.5


def test_numpy_export_matches_the_training_network():
    layers = build_network((8, 4), 6, seed=1)
    mean, std = np.zeros(16), np.ones(16)
    policy = export(layers, "classify", 4, mean, std, meta={})
    x = np.random.default_rng(0).normal(size=(5, 16))
    expected = dense.forward(layers, x.astype(np.float32))[-1]
    np.testing.assert_allclose([policy.forward(r) for r in x], expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(policy.forward(x), expected, rtol=1e-5, atol=1e-6)
    # and back: layers holding the policy's weights are the trained ones
    for (w, b), (w2, b2) in zip(layers, network_from(policy), strict=True):
        np.testing.assert_array_equal(w, w2)
        np.testing.assert_array_equal(b, b2)


def test_training_can_continue_from_a_policy(samples):
    cfg = FNNConfig(hidden=(16, 8), max_epochs=3, patience=2)
    first, _ = train_fnn(samples, cfg)
    again, _ = train_fnn(samples, cfg, init=first)
    assert again.meta["warm_start"] and not first.meta["warm_start"]
    np.testing.assert_array_equal(again.mean, first.mean)
    assert [w.shape for w in again.weights] == [w.shape for w in first.weights]
    # it starts where the first stopped: its held-out loss is no worse
    assert again.meta["val_loss"] <= first.meta["val_loss"] + 1e-6


def test_the_paper_head_regresses_over_the_rules_the_samples_hold(samples):
    three = samples[samples["type"] <= 2]
    policy, _ = train_fnn(three, FNNConfig(hidden=(8,), loss="paper", max_epochs=2))
    assert policy.head == "regress" and policy.n_rules == 3
    ranking, _ = policy.rule_ranking(three.iloc[0][:16].to_numpy(float))
    assert sorted(int(r) for r in ranking) == [0, 1, 2]


def test_policy_file_round_trip_and_errors(tmp_path, samples):
    policy, _ = train_fnn(samples, SMALL)
    path = tmp_path / "p.npz"
    policy.save(path)
    loaded = MLPPolicy.load(path)
    s = samples[STATE_COLUMNS].to_numpy()[3]
    np.testing.assert_allclose(loaded.forward(s), policy.forward(s), rtol=1e-5, atol=1e-6)
    assert path.stat().st_size < 100_000
    with pytest.raises(PolicyError, match="does not exist"):
        MLPPolicy.load(tmp_path / "none.npz")
    (tmp_path / "bad.npz").write_text("not a policy")
    with pytest.raises(PolicyError, match="not a usable FreeMesh policy"):
        MLPPolicy.load(tmp_path / "bad.npz")


def test_geometric_reference_policy():
    square_corner = np.array([0, 2, 0, 1, 0, 0, 1, 0, 2, 0, 3, 0, 2, 2, 0, 3], float)
    rules_, point = GeometricPolicy().rule_ranking(square_corner)
    assert rules_[0] is Rule.ADD_VERTEX
    np.testing.assert_allclose(point, [1, 1])
