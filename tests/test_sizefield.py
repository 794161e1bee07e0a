"""The boundary's size field (freemesh.geom.sizefield): hand-computable cases."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from freemesh.geom.sizefield import SizeField, grid_value, idw_grid, node_sizes


def square(n: int, side: float = 1.0) -> np.ndarray:
    """A counter-clockwise square with ``n`` equal segments per side."""
    t = np.linspace(0.0, side, n, endpoint=False)
    z, s = np.zeros(n), np.full(n, side)
    return np.concatenate(
        [np.c_[t, z], np.c_[s, t], np.c_[side - t, s], np.c_[z, side - t]]
    )


def test_node_size_is_the_mean_of_its_two_segments():
    ring = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    # segments 2, 1, 2, 1: node 0 lies between the last (1) and the first (2)
    assert node_sizes([ring]) == pytest.approx([1.5, 1.5, 1.5, 1.5])
    tri = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])  # segments 4, 5, 3
    assert node_sizes([tri]) == pytest.approx([3.5, 4.5, 4.0])


def test_uniform_spacing_gives_a_constant_field():
    field = SizeField.from_rings([square(10, side=5.0)])
    for x, y in [(2.5, 2.5), (0.1, 4.9), (1.3, 0.7), (-3.0, 9.0)]:
        assert field(x, y) == pytest.approx(0.5)


def test_two_points_weighted_by_inverse_squared_distance():
    points = np.array([[0.0, 0.0], [3.0, 0.0]])
    sizes = np.array([1.0, 4.0])
    grid = idw_grid(points, sizes, 0.0, 0.0, 1.0, 3, 0)
    # at x = 1: weights 1/1 and 1/4 -> (1 + 1) / 1.25 = 1.6; x = 2 mirrors it: (0.25 + 4) / 1.25
    assert grid[0] == pytest.approx([1.0, 1.6, 3.4, 4.0])


def test_bilinear_reading_is_exact_on_a_linear_grid():
    x0, y0, cell = -1.0, 2.0, 0.5
    jj, ii = np.mgrid[0:4, 0:6]
    grid = 3.0 + 2.0 * (x0 + ii * cell) - 1.0 * (y0 + jj * cell)
    for x, y in [(-1.0, 2.0), (0.3, 2.9), (1.5, 3.5), (0.75, 2.25)]:
        assert grid_value(grid, x0, y0, cell, x, y) == pytest.approx(3.0 + 2.0 * x - y)
    # outside the box the value is clamped to the border
    assert grid_value(grid, x0, y0, cell, -5.0, 2.0) == pytest.approx(3.0 + 2.0 * -1.0 - 2.0)


def test_graded_boundary_gives_a_graded_field():
    """Fine spacing along the bottom, coarse along the top: the size grows from bottom to top."""
    bottom = np.c_[np.linspace(0.0, 10.0, 41)[:-1], np.zeros(40)]
    right = np.c_[np.full(5, 10.0), np.linspace(0.0, 10.0, 6)[:-1]]
    top = np.c_[np.linspace(10.0, 0.0, 6)[:-1], np.full(5, 10.0)]
    left = np.c_[np.zeros(5), np.linspace(10.0, 0.0, 6)[:-1]]
    field = SizeField.from_rings([np.concatenate([bottom, right, top, left])])
    values = [field(5.0, y) for y in (0.5, 2.5, 5.0, 7.5, 9.5)]
    assert all(a < b for a, b in itertools.pairwise(values))
    assert 0.25 <= values[0] < 1.0 and 1.0 < values[-1] <= 2.0
