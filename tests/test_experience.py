"""Experience extraction (Fig. 19, Tables 1-2, 5) on hand-checkable meshes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from freemesh.extraction.rules import Rule
from freemesh.extraction.state import STATE_COLUMNS
from freemesh.learn.experience import (
    COLUMNS,
    ExtractionConfig,
    extract_samples,
    qualifies,
    samples_from_episodes,
)


def grid_mesh(nx: int, ny: int) -> tuple[np.ndarray, np.ndarray]:
    """A structured nx x ny grid of unit squares, CCW quads."""
    xs, ys = np.meshgrid(np.arange(nx + 1.0), np.arange(ny + 1.0))
    nodes = np.c_[xs.ravel(), ys.ravel()]
    quads = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            quads.append([a, a + 1, a + nx + 2, a + nx + 1])
    return nodes, np.array(quads)


CFG = ExtractionConfig(min_elements=5, second_ring_draws=0)


def test_a_mesh_qualifies_only_with_enough_good_elements():
    assert qualifies(np.full(21, 0.8), ExtractionConfig())
    assert not qualifies(np.full(20, 0.8), ExtractionConfig())  # "more than eta = 20"
    assert not qualifies(np.r_[np.full(30, 0.6)], ExtractionConfig())
    nodes, quads = grid_mesh(2, 2)
    assert extract_samples(nodes, quads).empty  # 4 good elements: not enough


def test_corner_element_with_its_neighbours_in_place_gives_rule_0():
    nodes, quads = grid_mesh(3, 3)
    df = extract_samples(nodes, quads, CFG)
    assert list(df.columns) == COLUMNS
    corner = df[(df["element"] == 0) & (df["removed"] == 0)]
    # Its front is the domain corner: chain (0,1) -> (0,0) -> (1,0), rule 0, point (1,1).
    assert corner["type"].tolist() == [int(Rule.ADD_VERTEX)]
    row = corner.iloc[0]
    np.testing.assert_allclose(row[["x", "y"]].to_numpy(float), [1.0, 1.0], atol=1e-12)
    state = row[STATE_COLUMNS].to_numpy(float).reshape(8, 2)
    np.testing.assert_allclose(state[:5], [[0, 2], [0, 1], [0, 0], [1, 0], [2, 0]], atol=1e-12)


def test_every_configuration_reproduces_its_element():
    nodes, quads = grid_mesh(3, 3)
    df = extract_samples(nodes, quads, CFG)
    # Rules 1 and 2 output P_r2 / P_l2 (Fig. 19c-d), which are in the state itself.
    r1 = df[df["type"] == int(Rule.CLOSE_RIGHT)]
    np.testing.assert_allclose(r1[["x", "y"]].to_numpy(), r1[["x_r2", "y_r2"]].to_numpy())
    r2 = df[df["type"] == int(Rule.CLOSE_LEFT)]
    np.testing.assert_allclose(r2[["x", "y"]].to_numpy(), r2[["x_l2", "y_l2"]].to_numpy())
    # In a unit grid every target is a unit step in the local frame.
    r0 = df[df["type"] == int(Rule.ADD_VERTEX)]
    np.testing.assert_allclose(r0[["x", "y"]].to_numpy(), np.ones((len(r0), 2)), atol=1e-12)
    r3 = df[df["type"] == int(Rule.ADD_TWO)]
    np.testing.assert_allclose(r3[["x", "y"]].to_numpy(), np.ones((len(r3), 2)), atol=1e-12)
    assert set(df["type"]) == {0, 1, 2, 3}


def test_golden_counts_on_a_grid():
    nodes, quads = grid_mesh(3, 3)
    df = extract_samples(nodes, quads, CFG)
    counts = df.groupby("element").size()
    assert len(counts) == 9
    assert counts.sum() == len(df)
    # The centre element has 8 neighbours: 2**8 configurations, some of them chains.
    assert counts[4] == GOLDEN_CENTRE
    assert len(df) == GOLDEN_TOTAL
    again = extract_samples(nodes, quads, CFG)
    pd.testing.assert_frame_equal(df, again)


GOLDEN_CENTRE = 80  # measured; a change means the configurations counted have changed
GOLDEN_TOTAL = 220


def test_second_ring_draws_add_fan_variety_deterministically():
    nodes, quads = grid_mesh(5, 5)
    base = extract_samples(nodes, quads, ExtractionConfig(min_elements=5, second_ring_draws=0))
    more = extract_samples(nodes, quads, ExtractionConfig(min_elements=5, second_ring_draws=3))
    assert len(more) > len(base)
    again = extract_samples(nodes, quads, ExtractionConfig(min_elements=5, second_ring_draws=3))
    pd.testing.assert_frame_equal(more, again)


def test_samples_from_episodes_picks_the_best_qualifying_ones():
    nodes, quads = grid_mesh(5, 5)
    q = np.full(25, 0.9)
    episodes = [
        {"episode": 0, "nodes": nodes, "quads": quads, "qualities": q},
        {"episode": 1, "nodes": nodes, "quads": quads[:10], "qualities": q[:10]},  # too few
        {"episode": 2, "nodes": nodes, "quads": quads, "qualities": q * 0.5},  # not good
    ]
    cfg = ExtractionConfig(second_ring_draws=0)
    samples, table = samples_from_episodes(episodes, cfg)
    assert [r["episode"] for r in table] == [0]
    assert table[0]["valid_elements"] == 25 and table[0]["samples"] == len(samples)
    assert table[0]["samples_per_valid_element"] == pytest.approx(len(samples) / 25)


def test_a_sample_sees_the_state_the_mesher_sees():
    """One definition of S_t: the sample of a corner element with nothing removed is the
    mesher's observation at that corner of the whole domain (fan points included)."""
    from freemesh.extraction.front import Front
    from freemesh.extraction.state import observe
    from freemesh.geom.domain import parse_domain

    nx, ny = 6, 4
    nodes, quads = grid_mesh(nx, ny)
    ring = list(range(nx + 1))  # bottom, right, top, left: counter-clockwise from node 0
    ring += [j * (nx + 1) + nx for j in range(1, ny + 1)]
    ring += [ny * (nx + 1) + i for i in range(nx - 1, -1, -1)]
    ring += [j * (nx + 1) for j in range(ny - 1, 0, -1)]
    front = Front.from_domain(parse_domain(nodes[ring].tolist()))
    expected, _ = observe(front, (0, 0))
    samples = extract_samples(nodes, quads, CFG)
    row = samples[(samples["element"] == 0) & (samples["removed"] == 0) & (samples["type"] == 0)]
    assert len(row) == 1
    np.testing.assert_allclose(row[STATE_COLUMNS].to_numpy()[0], expected, atol=1e-12)
    np.testing.assert_allclose(row[["x", "y"]].to_numpy()[0], [1.0, 1.0], atol=1e-12)


def test_targets_follow_the_unit_the_mesher_read_them_in():
    """With the mesher's unit twice eq. 13's (a size field asking for twice the spacing), the
    targets are half as far in local units; the states stay in eq. 13's frame."""
    nodes, quads = grid_mesh(3, 3)
    plain = extract_samples(nodes, quads, CFG)
    seen = []

    def twice(p0, scale):
        seen.append((tuple(p0), scale))
        return 2.0 * scale

    pulled = extract_samples(nodes, quads, CFG, unit=twice)
    pd.testing.assert_frame_equal(plain[STATE_COLUMNS], pulled[STATE_COLUMNS])
    for col in ("x", "y"):
        np.testing.assert_allclose(pulled[col], 0.5 * plain[col])
    assert seen and all(scale == 1.0 for _, scale in seen)  # unit squares: |P_0 P_r1| = 1
