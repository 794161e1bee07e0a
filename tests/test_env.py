"""The meshing environment: gymnasium contract, rewards (eq. 18), determinism, episode ends."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from shapes import grid_rectangle

from freemesh.extraction import rules, state
from freemesh.extraction.front import Front
from freemesh.extraction.policy import GeometricPolicy
from freemesh.extraction.rules import Rule
from freemesh.geom.domain import parse_domain
from freemesh.geom.quality import INVALID_REWARD
from freemesh.io.domain_files import load_domain
from freemesh.learn.env import OBS_CLIP, MeshEnv

DOMAINS = Path(__file__).resolve().parents[1] / "domains"


@pytest.fixture(scope="module")
def pentagon():
    return load_domain(DOMAINS / "pentagon.json")


def rectangle(w: int, h: int):
    return parse_domain({"name": f"rect{w}x{h}", "outer": grid_rectangle(w, h).tolist()})


def loops_of(front: Front) -> list[list[int]]:
    return [lp.ids.tolist() for lp in front.loops]


@pytest.mark.parametrize("rule_head", [False, True])
def test_check_env_passes(pentagon, rule_head):
    env = MeshEnv(pentagon, max_steps=50, rule_head=rule_head)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # float32 bounds, infinite Box, no spec: warnings only
        check_env(env, skip_render_check=True)


def test_spaces(pentagon):
    env = MeshEnv(pentagon)
    assert env.observation_space.shape == (16,)
    assert env.observation_space.dtype == np.float32
    assert env.action_space.shape == (2,)
    assert np.all(env.action_space.high == 1.5)
    env = MeshEnv(pentagon, rule_head=True, action_limit=2.0)
    assert env.action_space["rule"].n == 4
    assert np.all(env.action_space["point"].high == 2.0)


def test_valid_action_rewards_quality_and_invalid_changes_nothing(pentagon):
    env = MeshEnv(pentagon)
    obs, _ = env.reset(seed=0)
    # A point outside the region (behind P_0): -0.1, nothing changes.
    before = (obs.copy(), loops_of(env.front), env.front.n_nodes)
    obs2, r, terminated, truncated, info = env.step(np.array([-1.0, -1.0], np.float32))
    assert r == INVALID_REWARD
    assert not info["valid"] and info["reason"]
    assert not terminated and not truncated
    np.testing.assert_array_equal(obs2, before[0])
    assert loops_of(env.front) == before[1] and env.front.n_nodes == before[2]
    assert env.front.elements == [] and env.element_qualities == []
    # The square's corner (1, 1) at the right-angled reference vertex: a valid element.
    obs3, r, _, _, info = env.step(np.array([1.0, 1.0], np.float32))
    assert info["valid"] and info["reason"] == ""
    assert 0.0 < r <= 1.0
    assert r == pytest.approx(np.sqrt(info["eta_e"] * info["eta_b"]))
    assert info["elements"] == 1 and len(env.element_qualities) == 1
    assert not np.array_equal(obs3, before[0])


def test_reward_matches_rules_evaluate_for_an_ordinary_element(pentagon):
    env = MeshEnv(pentagon)
    env.reset(seed=0)
    front = env.front.copy()
    v = front.reference_vertex()
    _, frame = state.observe(front, v)
    point = np.array([0.9, 1.2])
    cand = rules.propose(front, v, Rule.ADD_VERTEX, frame.to_global(point))
    eta_e, eta_b = rules.evaluate(front, cand)
    _, r, _, _, info = env.step(point.astype(np.float32))
    assert info["eta_e"] == pytest.approx(eta_e) and info["eta_b"] == pytest.approx(eta_b)
    assert r == pytest.approx(np.sqrt(eta_e * eta_b))


def test_snapping_onto_p_r2_scores_the_angle_left_at_the_snapped_vertex():
    # 2 x 2 grid square minus one unit square: an L of 8 edges. Rule 0 at (1, 0) with the point
    # near (2, 1) = P_r2 closes the square (1,0)-(2,0)-(2,1)-(1,1): P_r1 = (2, 0) is used up,
    # and the junction is (2, 1), where 180 - 90 = 90 degrees remain: no penalty.
    ring = np.array([[1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1], [1, 1]], float)
    front = Front.from_rings([ring])
    cand = rules.propose(front, (0, 0), Rule.ADD_VERTEX, np.array([2.05, 1.0]))
    assert rules.check(front, cand).ok and cand.other_ids == (2,)
    # P_r1 = (2, 0) is used up; the junction angles: 270 - 90 at (1, 1), 180 - 90 at (2, 1).
    assert rules.junction_angles(front, cand) == pytest.approx([180.0, 90.0])


def test_deterministic_given_the_seed(pentagon):
    square = rectangle(4, 3)
    runs = []
    for _ in range(2):
        env = MeshEnv([pentagon, square], max_steps=40)
        rng = np.random.default_rng(7)
        trace = []
        for seed in (3, 4, 5):
            obs, info = env.reset(seed=seed)
            trace.append((info["domain"], obs.tobytes()))
            done = False
            while not done:
                a = np.clip(1.0 + rng.standard_normal(2), -1.5, 1.5).astype(np.float32)
                obs, r, term, trunc, info = env.step(a)
                trace.append((obs.tobytes(), r, term, trunc, info["reason"]))
                done = term or trunc
        runs.append(trace)
    assert runs[0] == runs[1]


def test_reset_seed_picks_the_domain(pentagon):
    env = MeshEnv([pentagon, rectangle(4, 3)])
    names = {env.reset(seed=s)[1]["domain"] for s in range(20)}
    assert names == {"pentagon", "rect4x3"}
    picks = [env.reset(seed=s)[1]["domain"] for s in range(10)]
    assert picks == [env.reset(seed=s)[1]["domain"] for s in range(10)]


def test_truncated_at_max_steps(pentagon):
    env = MeshEnv(pentagon, max_steps=5)
    env.reset(seed=0)
    bad = np.array([-1.0, -1.0], np.float32)
    for _ in range(4):
        *_, terminated, truncated, _ = env.step(bad)
        assert not terminated and not truncated
    *_, terminated, truncated, _ = env.step(bad)
    assert truncated and not terminated
    env.reset(seed=0)
    assert env.steps == 0 and env.front.elements == []


def test_point_1_1_fills_a_rectangle_with_unit_squares():
    domain = rectangle(5, 3)
    env = MeshEnv(domain, max_steps=100)
    env.reset(seed=0)
    total, steps, terminated = 0.0, 0, False
    while not terminated:
        _, r, terminated, truncated, info = env.step(np.array([1.0, 1.0], np.float32))
        assert info["valid"] and not truncated
        total += r
        steps += 1
    # Four-vertex loops left over are closed automatically: fewer steps than elements.
    assert steps < 15
    assert env.front.done and env.front.area() == 0
    assert env.front.elements_area() == pytest.approx(domain.area)
    nodes, quads, qualities = env.episode_mesh()
    assert quads.shape == (15, 4) and nodes.shape[1] == 2 and quads.max() < len(nodes)
    np.testing.assert_allclose(qualities, 1.0)
    assert total == pytest.approx(15.0)  # every element a unit square with eta_b = 1
    with pytest.raises(RuntimeError):
        env.step(np.array([1.0, 1.0], np.float32))


def test_rule_head_with_sensible_rules_fills_a_rectangle():
    domain = rectangle(6, 4)
    env = MeshEnv(domain, max_steps=200, rule_head=True)
    obs, _ = env.reset(seed=0)
    policy = GeometricPolicy()
    terminated = truncated = False
    while not (terminated or truncated):
        ranking, point = policy.rule_ranking(obs.astype(np.float64))
        for rule in ranking:  # invalid tries leave the state as it was: try the next rule
            action = {"rule": int(rule), "point": np.asarray(point, np.float32)}
            obs, _, terminated, truncated, info = env.step(action)
            if info["valid"] or terminated or truncated:
                break
    assert terminated
    assert env.front.area() == 0
    assert env.front.elements_area() == pytest.approx(domain.area)
    assert len(env.element_qualities) == len(env.front.elements) == 24


def test_observation_is_clipped():
    # A very short edge P_0 P_r1 at the reference vertex scales the state up by 1000.
    ring = [[0, 0], [0.001, 0], [10, 0], [10, 10], [5, 10], [0, 10]]
    env = MeshEnv(parse_domain({"name": "short", "outer": ring}))
    obs, _ = env.reset(seed=0)
    assert np.all(np.isfinite(obs)) and np.abs(obs).max() == OBS_CLIP


def test_patience_ends_an_episode_after_invalid_steps_in_a_row(pentagon):
    env = MeshEnv(pentagon, max_steps=1000, patience=3)
    env.reset(seed=0)
    bad = np.array([-1.0, -1.0], np.float32)  # behind the front: never a valid quad
    good = np.array([1.0, 1.0], np.float32)
    for action in (bad, bad, good, bad, bad):  # a valid step starts the count again
        *_, terminated, truncated, info = env.step(action)
        assert not terminated and not truncated
    assert info["elements"] == 1 and env.failures == 2
    *_, terminated, truncated, info = env.step(bad)
    assert truncated and not terminated and env.steps == 6
    env.reset(seed=0)
    assert env.failures == 0
    with pytest.raises(ValueError):
        MeshEnv(pentagon, patience=0)


def test_max_steps_is_a_hard_cap_with_patience(pentagon):
    env = MeshEnv(pentagon, max_steps=4, patience=100)
    env.reset(seed=0)
    ends = [env.step(np.array([-1.0, -1.0], np.float32))[3] for _ in range(4)]
    assert ends == [False, False, False, True]


@pytest.mark.parametrize(("closure", "last_reward"), [("every", 1.0 + 10.0), ("last", 10.0)])
def test_closure_of_the_last_four_loop_and_the_completion_reward(closure, last_reward):
    # Unit squares from the left: the last cut leaves the four-vertex loop of the last square.
    env = MeshEnv(rectangle(3, 2), max_steps=50, closure=closure, completion_reward=10.0)
    env.reset(seed=0)
    rewards, terminated = [], False
    while not terminated:
        _, r, terminated, truncated, info = env.step(np.array([1.0, 1.0], np.float32))
        assert info["valid"] and not truncated
        rewards.append(r)
    # every cut a unit square (eq. 18: 1); the step that fills the domain earns +10, and the
    # closing quad its own eq. 18 reward with "every", nothing with "last" (the authors' env)
    assert rewards == pytest.approx([1.0] * (len(rewards) - 1) + [1.0 + last_reward])
    assert len(env.element_qualities) == len(env.front.elements) == 6


def test_last_closure_closes_a_four_loop_only_when_it_is_the_front_s_last():
    env = MeshEnv(rectangle(1, 1), closure="last")
    env.reset(seed=0)
    only = env.front.loops[0]
    env.front.loops.append(only)  # a stand-in second loop: the four-loop is not the last
    assert env._close_last() == 0.0 and not env.front.elements
    env.front.loops.pop()
    assert env._close_last() == 0.0  # the closing quad earns nothing of its own
    assert env.front.done and len(env.front.elements) == len(env.element_qualities) == 1
