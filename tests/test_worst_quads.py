"""The worst-quad optimisation: raises the least scaled Jacobian, never inverts, keeps the
boundary, and leaves a mesh with nothing below its threshold untouched."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from freemesh.assess.metrics import scaled_jacobian
from freemesh.extraction.smoothing import smooth
from freemesh.extraction.worst_quads import corner_sj


def _grid(n: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An n x n grid of unit squares: nodes, CCW quads, the boundary mask."""
    xs, ys = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0))
    nodes = np.c_[xs.ravel(), ys.ravel()]
    k = lambda i, j: j * (n + 1) + i  # noqa: E731
    quads = np.array(
        [[k(i, j), k(i + 1, j), k(i + 1, j + 1), k(i, j + 1)] for j in range(n) for i in range(n)]
    )
    fixed = (nodes[:, 0] == 0) | (nodes[:, 0] == n) | (nodes[:, 1] == 0) | (nodes[:, 1] == n)
    return nodes, quads, fixed


def test_corner_sj_is_the_least_corner_sine():
    # A unit square: 1. A rhombus of 30 degrees: sin 30 = 0.5, by hand.
    x = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert corner_sj(x, np.arange(4)) == 1.0
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    rhombus = np.array([[0.0, 0.0], [1.0, 0.0], [1.0 + c, s], [c, s]])
    assert abs(corner_sj(rhombus, np.arange(4)) - 0.5) < 1e-12
    # Clockwise: negative.
    assert corner_sj(x[::-1].copy(), np.arange(4)) == -1.0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-0.45, 0.45), min_size=8, max_size=8))
def test_corner_sj_matches_the_metric(jitter):
    x = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) + np.reshape(jitter, (4, 2))
    assert abs(corner_sj(x, np.arange(4)) - scaled_jacobian(x[None])[0]) < 1e-12


def test_a_pulled_node_is_put_where_its_quads_are_best():
    nodes, quads, fixed = _grid(4)
    centre = 2 * 5 + 2
    nodes[centre] += [0.8, 0.7]  # four quads round it: one close to a sliver
    before = scaled_jacobian(nodes[quads])
    out = smooth(nodes, quads, fixed, "laplacian", 0, optimize_below=0.9)
    after = scaled_jacobian(out[quads])
    assert np.array_equal(out[fixed], nodes[fixed])
    assert after.min() > before.min() + 0.3 and after.min() > 0.95
    assert (after > 0).all()


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_random_interior_moves_never_lower_the_worst_quad(seed):
    nodes, quads, fixed = _grid(5)
    rng = np.random.default_rng(seed)
    moved = nodes.copy()
    moved[~fixed] += rng.uniform(-0.35, 0.35, size=(int((~fixed).sum()), 2))
    before = scaled_jacobian(moved[quads])
    out = smooth(moved, quads, fixed, "laplacian", 0, optimize_below=0.8)
    after = scaled_jacobian(out[quads])
    assert after.min() >= before.min() - 1e-12
    assert (after > 0).all() and np.array_equal(out[fixed], moved[fixed])


def test_nothing_below_the_threshold_moves_nothing():
    nodes, quads, fixed = _grid(3)
    out = smooth(nodes, quads, fixed, "laplacian", 0, optimize_below=0.99)
    assert np.array_equal(out, nodes)
