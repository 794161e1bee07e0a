"""A2C (Algorithm 1): the TD update checked by hand, and short seeded training runs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from freemesh.extraction.rules import Rule
from freemesh.learn.a2c import (
    A2CConfig,
    ActorCritic,
    _sample,
    load,
    log_prob,
    save,
    td_update,
    train,
)
from freemesh.learn.dense import SGD, Adam

PENTAGON = Path(__file__).resolve().parents[1] / "domains" / "pentagon.json"


def constant_net(
    b_v: float, b_mu, rule_head: bool = False, b_rule=None, log_std=None
) -> ActorCritic:
    """All weights and the hidden biases zero: the hidden layer outputs 0 for every state, so
    ``V(s) = b_v``, ``mu(s) = b_mu`` (and the rule logits ``b_rule``) whatever ``s`` is; with
    ``log_std`` a learnt log sigma starting there."""
    model = ActorCritic(hidden=8, rule_head=rule_head, learn_std=log_std is not None)
    for p in model.parameters():
        p[...] = 0.0
    state = model.state_dict()
    state["critic.bias"][...] = b_v
    state["actor.bias"][...] = b_mu
    if rule_head:
        state["rule.bias"][...] = b_rule
    if log_std is not None:
        state["actor.log_std"][...] = log_std
    return model


def states(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.normal(size=16).astype(np.float32), rng.normal(size=16).astype(np.float32)


def current_log_prob(model, s, a_raw, rule, std) -> float:
    mu, _, logits = model(s)
    return log_prob(mu, logits, a_raw, rule, std)[0]


@pytest.mark.parametrize(
    ("r", "done"), [(0.8, False), (0.8, True), (-0.1, False), (-0.1, True), (0.05, False)]
)
def test_td_update_by_hand(r, done):
    b_v, b_mu, std, gamma, lr = 0.3, [0.2, -0.4], 0.5, 0.99, 0.1
    a_raw = np.array([1.1, 0.35], np.float32)
    model = constant_net(b_v, b_mu)
    optimizer = SGD(model.parameters(), lr=lr)
    s, s_next = states()
    logp_before = current_log_prob(model, s, a_raw, None, std)

    out = td_update(model, optimizer, s, a_raw, None, r, s_next, done, gamma, std)

    # eq. 12, V(s) = V(s') = b_v for the constant network.
    td_error = r + gamma * b_v * (1 - done) - b_v
    assert out["td_error"] == pytest.approx(td_error, abs=1e-6)
    assert out["critic_loss"] == pytest.approx(0.5 * td_error**2, abs=1e-6)
    # Critic: d(0.5 td^2)/d b_v = td * d td/d b_v = -td (V(s') is a constant target), so SGD
    # moves b_v by +lr * td (eq. 11).
    state = model.state_dict()
    assert state["critic.bias"][0] == pytest.approx(b_v + lr * td_error, abs=1e-6)
    # Actor: d(-td * log N(a; mu, std))/d mu = -td * (a - mu) / std^2, so mu moves by
    # +lr * td * (a - mu) / std^2 per coordinate (eq. 10).
    expected_mu = np.array(b_mu) + lr * td_error * (a_raw - np.array(b_mu)) / std**2
    np.testing.assert_allclose(state["actor.bias"], expected_mu, atol=1e-6)
    # Every weight and hidden bias gets zero gradient: the hidden layer's output is 0.
    for name, p in state.items():
        if name not in ("critic.bias", "actor.bias"):
            assert np.count_nonzero(p) == 0, name
    # The reported log-prob is the Normal(mu, std) density of the unclipped action.
    z = (a_raw - np.array(b_mu)) / std
    expected_logp = float(np.sum(-0.5 * z**2 - math.log(std) - 0.5 * math.log(2 * math.pi)))
    assert out["log_prob"] == pytest.approx(expected_logp, abs=1e-5)
    assert logp_before == pytest.approx(expected_logp, abs=1e-5)
    # A positive TD error makes the taken action more likely, a negative one less.
    logp_after = current_log_prob(model, s, a_raw, None, std)
    assert np.sign(logp_after - logp_before) == np.sign(td_error)


def test_td_update_with_the_rule_head_by_hand():
    b_v, b_mu, b_rule, std, gamma, lr = -0.2, [0.5, 0.5], [0.1, -0.3, 0.2, 0.0], 1.0, 0.99, 0.05
    s, s_next = states(1)
    a_raw = np.array([0.9, 1.4], np.float32)
    probs = np.exp(b_rule) / np.sum(np.exp(b_rule))
    for rule, moves_point in ((Rule.ADD_TWO, True), (Rule.CLOSE_RIGHT, False)):
        model = constant_net(b_v, b_mu, rule_head=True, b_rule=b_rule)
        optimizer = SGD(model.parameters(), lr=lr)
        before = current_log_prob(model, s, a_raw, int(rule), std)
        out = td_update(model, optimizer, s, a_raw, int(rule), 0.7, s_next, False, gamma, std)
        td_error = 0.7 + gamma * b_v - b_v
        assert out["td_error"] == pytest.approx(td_error, abs=1e-6)
        # d log softmax(b)[k] / d b = onehot(k) - softmax(b).
        expected = np.array(b_rule) + lr * td_error * (np.eye(4)[int(rule)] - probs)
        np.testing.assert_allclose(model.state_dict()["rule.bias"], expected, atol=1e-6)
        # Rules 1 and 2 ignore the point: its log-density is not in log pi, the means stay.
        mu = model.state_dict()["actor.bias"]
        if moves_point:
            np.testing.assert_allclose(mu, np.array(b_mu) + lr * td_error * (a_raw - b_mu))
        else:
            np.testing.assert_array_equal(mu, np.array(b_mu))
        assert current_log_prob(model, s, a_raw, int(rule), std) > before  # td_error > 0


def test_network_shape():
    model = ActorCritic()
    assert model.state_dict()["shared.weight"].shape == (128, 16)  # torch's (outputs, inputs)
    mu, v, logits = model(np.zeros((5, 16)))
    assert mu.shape == (5, 2) and v.shape == (5,) and logits is None
    mu, v, logits = ActorCritic(rule_head=True)(np.zeros(16))
    assert mu.shape == (2,) and v.shape == () and logits.shape == (4,)


def test_paper_defaults():
    cfg = A2CConfig()
    assert (cfg.hidden, cfg.lr, cfg.gamma, cfg.action_std, cfg.action_limit) == (
        128,
        1e-4,
        0.99,
        1.0,
        1.5,
    )
    # FreeMesh's two additions are on by default; the paper profile has the authors' versions
    assert cfg.rule_head and cfg.auto_close and cfg.closure == "every"
    # and the paper's fixed sigma, T as a step count, all four rules, no completion reward
    assert not cfg.learn_std and cfg.patience is None and cfg.rules == (0, 1, 2, 3)
    assert cfg.completion_reward == 0.0


def _strip(records):
    return [
        {k: v for k, v in r.items() if k not in ("nodes", "quads", "qualities")} for r in records
    ]


@pytest.fixture(scope="module")
def short_run():
    cfg = A2CConfig(episodes=30, max_steps=60, seed=0, rule_head=False)
    return cfg, train(PENTAGON, cfg)


def test_short_training_run_has_golden_numbers(short_run):
    _, (_, records) = short_run
    assert len(records) == 30
    # Measured with the float64 numpy network of freemesh.learn.dense (the same on every CPU),
    # seed 0, rules.DEFAULT_TOLERANCES of min_junction_deg 20 and min_area_ratio 0.05: pinned so
    # that changes to the environment, the validity tests, the reward or the update show up
    # (re-measure after a deliberate change).
    assert [r["elements"] for r in records[:10]] == [5, 10, 5, 15, 6, 10, 16, 6, 21, 14]
    assert [r["elements_q07"] for r in records[:10]] == [5, 8, 2, 4, 3, 6, 11, 3, 8, 7]
    np.testing.assert_allclose(
        [r["return"] for r in records[:5]],
        [-0.970379, 3.532673, -1.860023, 7.281481, -0.611473],
        atol=1e-4,
    )
    for r in records:
        assert r["steps"] == 60 and not r["terminated"]
        assert r["elements"] == len(r["quads"]) == len(r["qualities"])
        assert r["elements"] >= r["elements_q0"] >= r["elements_q03"] >= r["elements_q05"]
        assert r["elements_q05"] >= r["elements_q07"]
        assert r["elements_q07"] == np.count_nonzero(r["qualities"] > 0.7)
        assert r["valid_steps"] <= r["steps"]


def test_same_seed_gives_identical_records(short_run):
    cfg, (model, records) = short_run
    logged = []
    model2, again = train(PENTAGON, cfg, log=logged.append)
    assert _strip(again) == _strip(records)
    assert len(logged) == 30 and logged[-1]["episode"] == 29
    for a, b in zip(records, again, strict=True):
        np.testing.assert_array_equal(a["nodes"], b["nodes"])
        np.testing.assert_array_equal(a["quads"], b["quads"])
        np.testing.assert_array_equal(a["qualities"], b["qualities"])
    for p, q in zip(model.parameters(), model2.parameters(), strict=True):
        np.testing.assert_array_equal(p, q)
    _, other = train(PENTAGON, A2CConfig(episodes=3, max_steps=60, seed=1, rule_head=False))
    assert _strip(other) != _strip(records[:3])


def test_rule_head_run_and_keep_meshes_off():
    cfg = A2CConfig(episodes=5, max_steps=40, seed=3, rule_head=True, keep_meshes=False)
    model, records = train(PENTAGON, cfg)
    assert model.rule_head and "rule.weight" in model.state_dict() and len(records) == 5
    assert "nodes" not in records[0]
    assert all(r["steps"] == 40 for r in records)
    assert sum(r["elements"] for r in records) > 0


def test_save_and_load_round_trip(tmp_path):
    model = ActorCritic(hidden=32, rule_head=True, seed=5)
    save(model, tmp_path / "new" / "a2c.pt", A2CConfig(hidden=32, rule_head=True))
    again = load(tmp_path / "new" / "a2c.pt")
    x = np.random.default_rng(0).normal(size=(3, 16))
    for u, v in zip(model(x), again(x), strict=True):
        np.testing.assert_array_equal(u, v)
    # the same network gives the same bytes (torch names its records after the file otherwise)
    save(model, tmp_path / "again.pt", A2CConfig(hidden=32, rule_head=True))
    assert (tmp_path / "again.pt").read_bytes() == (tmp_path / "new" / "a2c.pt").read_bytes()


def test_log_sigma_gradient_by_hand():
    # sigma = (1, 0.5): z = a - mu = (0.9, 0.75), z^2 / sigma^2 = (0.81, 2.25), so
    # d log pi / d log sigma = z^2 / sigma^2 - 1 = (-0.19, 1.25) and d log pi / d mu =
    # z / sigma^2 = (0.9, 3.0).
    b_v, b_mu, gamma, lr, r = 0.3, [0.2, -0.4], 0.99, 0.1, 0.8
    log_std = np.array([0.0, math.log(0.5)])
    a_raw = np.array([1.1, 0.35])
    model = constant_net(b_v, b_mu, log_std=log_std)
    np.testing.assert_allclose(model.std(), [1.0, 0.5], rtol=1e-15)
    logp, grad_mu, _, grad_log_std = log_prob(np.array(b_mu), None, a_raw, None, 1.0, log_std)
    np.testing.assert_allclose(grad_log_std, [-0.19, 1.25], atol=1e-12)
    np.testing.assert_allclose(grad_mu, [0.9, 3.0], atol=1e-12)
    expected = -0.5 * (0.81 + 2.25) - math.log(0.5) - math.log(2 * math.pi)
    assert logp == pytest.approx(expected, abs=1e-12)
    # One SGD step on -td * log pi: log sigma += lr * td * (z^2 / sigma^2 - 1).
    s, s_next = states()
    out = td_update(
        model, SGD(model.parameters(), lr=lr), s, a_raw, None, r, s_next, False, gamma, 1.0
    )
    td = r + gamma * b_v - b_v
    assert out["td_error"] == pytest.approx(td, abs=1e-12)
    np.testing.assert_allclose(model.log_std, log_std + lr * td * np.array([-0.19, 1.25]))
    np.testing.assert_allclose(
        model.state_dict()["actor.bias"], np.array(b_mu) + lr * td * np.array([0.9, 3.0])
    )
    # Rules 1 and 2 ignore the point: no gradient for sigma either.
    assert not np.any(log_prob(np.zeros(2), np.zeros(4), a_raw, 1, 1.0, log_std)[3])


def test_log_sigma_takes_the_same_adam_step():
    # Adam's first step moves every parameter with a gradient by lr * sign(-gradient).
    log_std = np.zeros(2)
    model = constant_net(0.3, [0.2, -0.4], log_std=log_std)
    optimizer = Adam(model.parameters(), lr=1e-3)
    assert optimizer.params[-1] is model.log_std
    a_raw = np.array([1.4, -0.45])  # z = (1.2, -0.05): z^2 - 1 = (0.44, -0.9975)
    s, s_next = states()
    out = td_update(model, optimizer, s, a_raw, None, 0.8, s_next, False, 0.99, 1.0)
    assert out["td_error"] > 0
    np.testing.assert_allclose(model.log_std, [1e-3, -1e-3], rtol=1e-4)


def test_masked_rule_is_never_chosen():
    # rule 3's logit dwarfs the others: without the mask it is (almost) always drawn
    b_rule = [0.0, 0.0, 0.0, 50.0]
    model = constant_net(0.0, [0.0, 0.0], rule_head=True, b_rule=b_rule)
    s = np.zeros(16, np.float32)
    rng = np.random.default_rng(0)
    masked = A2CConfig(rules=(0, 1, 2))
    drawn = {_sample(model, s, rng, masked)[1] for _ in range(300)}
    assert drawn == {0, 1, 2}
    assert {_sample(model, s, rng, A2CConfig())[1] for _ in range(50)} == {3}
    # log pi over the allowed rules only (1/3 each), the masked logit gets no gradient
    logp, _, grad_logits, _ = log_prob(
        np.zeros(2), np.array(b_rule), np.zeros(2), 2, 1.0, None, (0, 1, 2)
    )
    assert logp == pytest.approx(-math.log(3.0), abs=1e-12)
    np.testing.assert_allclose(grad_logits, [-1 / 3, -1 / 3, 2 / 3, 0.0], atol=1e-12)


def test_config_checks_rules_and_patience():
    assert A2CConfig(rules=(2, 0, 1)).rules == (0, 1, 2)
    for bad in ((), (0, 0), (0, 4)):
        with pytest.raises(ValueError):
            A2CConfig(rules=bad)
    with pytest.raises(ValueError):
        A2CConfig(patience=0)


PAPER_LIKE = A2CConfig(
    episodes=6,
    max_steps=150,
    patience=20,
    seed=2,
    rule_head=True,
    rules=(0, 1, 2),
    learn_std=True,
    closure="last",
    completion_reward=10.0,
)


def test_paper_like_run_is_deterministic_and_ends_by_patience():
    model, records = train(PENTAGON, PAPER_LIKE)
    model2, again = train(PENTAGON, PAPER_LIKE)
    assert _strip(again) == _strip(records)
    for p, q in zip(model.parameters(), model2.parameters(), strict=True):
        np.testing.assert_array_equal(p, q)
    assert model.learn_std and not np.array_equal(model.log_std, np.zeros(2))  # it learnt
    for r in records:
        # sigma after the episode is in its record; an unfinished one ended by patience
        assert r["sigma_x"] > 0 and r["sigma_y"] > 0
        assert r["terminated"] or r["steps"] < PAPER_LIKE.max_steps
    assert {r["sigma_x"] for r in records} != {1.0}


def test_save_and_load_a_learnt_sigma(tmp_path):
    model = constant_net(0.1, [0.0, 0.0], rule_head=True, b_rule=[0, 0, 0, 0], log_std=[0.2, -0.3])
    save(model, tmp_path / "a2c.pt", PAPER_LIKE)
    again = load(tmp_path / "a2c.pt")
    assert again.learn_std
    np.testing.assert_array_equal(again.log_std, model.log_std)
    # a config without the later fields saves without them (files as before they existed)
    from freemesh.learn.a2c import _saved_config

    assert "learn_std" not in _saved_config(A2CConfig())
    assert _saved_config(PAPER_LIKE)["learn_std"] is True
