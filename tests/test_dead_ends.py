"""Dead vertices (freemesh.extraction.dead_ends) and the front's search order passing them over."""

from __future__ import annotations

import numpy as np
from shapes import grid_rectangle

from freemesh.extraction.dead_ends import DeadEnds
from freemesh.extraction.front import Front


def rectangle_front() -> Front:
    return Front.from_rings([grid_rectangle(10, 4)])  # 28 vertices, corners 0, 10, 14, 24


def test_lowest_vertices_pass_over_the_flagged_nodes():
    front = rectangle_front()
    assert front.lowest_vertices(2) == [(0, 0), (0, 10)]  # two of the four corners
    skip = np.zeros(front.n_nodes, dtype=bool)
    skip[[0, 14]] = True
    assert front.lowest_vertices(2, skip=skip) == [(0, 10), (0, 24)]
    assert front.lowest_vertices(2, loop=0, skip=skip) == [(0, 10), (0, 24)]
    # Flags shorter than the node array: the nodes beyond them are not skipped.
    assert front.lowest_vertices(1, skip=np.zeros(3, dtype=bool)) == [(0, 0)]
    # More wanted than alive: only the alive ones.
    every = np.ones(front.n_nodes, dtype=bool)
    every[5] = False
    assert front.lowest_vertices(4, skip=every) == [(0, 5)]


def test_a_dead_vertex_stays_dead_until_a_cut_lands_within_its_reach():
    front = rectangle_front()
    dead = DeadEnds()
    assert dead.skip(False) is None and len(dead) == 0
    # Corner (0, 0): unit edges, policy point one unit away -> reach 1.25 * 3 = 3.75.
    dead.mark(front, (0, 0), False, 1.0, np.array([1.0, 0.0]))
    assert len(dead) == 1 and dead.skip(False)[0] and not dead.skip(True)[0]
    far = np.array([[6.0, 1.0], [7.0, 1.0], [7.0, 2.0], [6.0, 2.0]])
    dead.touch(far)  # 5 units away
    assert dead.skip(False)[0]
    near = np.array([[3.0, 1.0], [4.0, 1.0], [4.0, 2.0], [3.0, 2.0]])  # 3.16 units away
    dead.touch(near)
    assert len(dead) == 0 and dead.skip(False) is None


def test_dead_to_the_full_search_is_dead_to_the_first_pass_and_clear_forgets_all():
    front = rectangle_front()
    dead = DeadEnds()
    dead.mark(front, (0, 10), True, 1.0, np.array([0.5, 0.5]))
    node = int(front.loops[0].ids[10])
    assert dead.skip(True)[node] and dead.skip(False)[node]
    dead.clear()
    assert dead.skip(True) is None and len(dead) == 0


def test_flags_grow_with_the_node_ids():
    front = Front.from_rings([grid_rectangle(200, 200, step=1.0)])  # 800 nodes > 256 flags
    dead = DeadEnds()
    dead.mark(front, (0, 700), False, 1.0, np.array([1.0, 0.0]))
    flags = dead.skip(False)
    assert len(flags) >= 701 and flags[700] and flags.sum() == 1
