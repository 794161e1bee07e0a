"""Element validity (Fig. 13): every reason, each on a hand-built front."""

from __future__ import annotations

import numpy as np
import pytest
from shapes import grid_rectangle

from freemesh.extraction import rules
from freemesh.extraction.front import Front
from freemesh.extraction.rules import Rule


def front_of(ring) -> Front:
    return Front.from_rings([np.asarray(ring, float)])


def reason(front, vertex, rule, point=None) -> str:
    cand = rules.propose(front, vertex, rule, None if point is None else np.asarray(point, float))
    return rules.check(front, cand).reason


def test_a_good_element_is_valid_and_scored():
    f = front_of(grid_rectangle(4, 4))
    cand = rules.propose(f, (0, 0), Rule.ADD_VERTEX, np.array([1.0, 1.0]))
    assert rules.check(f, cand).ok
    eta_e, eta_b = rules.evaluate(f, cand)
    assert eta_e == pytest.approx(1.0)
    # Remaining angles at P_l1 = (0,1) and P_r1 = (1,0): 180 - 90 = 90 each: no penalty.
    assert rules.junction_angles(f, cand) == pytest.approx([90.0, 90.0])
    assert eta_b == pytest.approx(1.0)


def test_new_point_outside_the_remaining_region():
    f = front_of(grid_rectangle(4, 1))  # a strip one unit high
    assert (
        reason(f, (0, 0), Rule.ADD_VERTEX, [1.5, 1.5]) == "new point outside the remaining region"
    )


def test_non_convex_and_inverted_elements():
    f = front_of(grid_rectangle(4, 4))
    assert reason(f, (0, 0), Rule.ADD_VERTEX, [0.1, 0.1]) == "element not strictly convex"
    assert reason(f, (0, 0), Rule.ADD_VERTEX, [-1, -1]) == "element not strictly convex"
    # A flat corner gives a degenerate quad for the closing rules.
    assert reason(f, (0, 1), Rule.CLOSE_RIGHT) == "element not strictly convex"


def test_element_edge_crossing_the_front():
    # A square with a thin notch coming down from the top between x = 1.5 and 1.6.
    ring = [
        [0, 0],
        [1, 0],
        [2, 0],
        [3, 0],
        [4, 0],
        [4, 4],
        [1.6, 4],
        [1.6, 0.5],
        [1.5, 0.5],
        [1.5, 4],
        [0, 4],
        [0, 3],
        [0, 2],
        [0, 1],
    ]
    f = front_of(ring)
    assert reason(f, (0, 0), Rule.ADD_VERTEX, [2.0, 1.2]) == "element edge crosses the front"


NOTCH = [
    [0, 0],
    [1, 0],
    [2, 0],
    [3, 0],
    [4, 0],
    [4, 4],
    [1.6, 4],
    [1.6, 0.5],
    [1.5, 0.5],
    [1.5, 4],
    [0, 4],
    [0, 3],
    [0, 2],
    [0, 1],
]


def test_new_point_too_close_to_the_front():
    f = front_of(NOTCH)
    # 0.15 from the notch's wall, 0.43 from its nearest vertex (beyond the snap radius, 0.4).
    r = reason(f, (0, 0), Rule.ADD_VERTEX, [1.35, 0.9])
    assert r in ("new point too close to the front", "new edge too close to the front")


def test_point_near_a_vertex_snaps_to_it():
    f = front_of(NOTCH)
    cand = rules.propose(f, (0, 0), Rule.ADD_VERTEX, np.array([1.3, 0.6]))
    assert cand.other_ids == (8,)  # (1.5, 0.5), 0.22 away
    np.testing.assert_allclose(cand.quad[3], [1.5, 0.5])


def test_junction_sliver_is_refused():
    f = front_of(grid_rectangle(4, 4))
    # The remaining angle at P_r1 = (1, 0) would be atan(0.035 / 0.5) = 4 degrees (< 5), while
    # the quad's corner there, 176 degrees, is still convex (< 178); no vertex within 0.4.
    r = reason(f, (0, 0), Rule.ADD_VERTEX, [1.5, 0.035])
    assert r == "element leaves a sliver at a junction"


def test_new_edge_too_close_to_a_front_vertex():
    ring = [[0, 0], [1, 0], [2, 0], [2, 2], [1.2, 2], [0.55, 1.06], [0, 2], [0, 1]]
    f = front_of(ring)
    assert reason(f, (0, 0), Rule.ADD_VERTEX, [1.0, 1.0]) == "new edge too close to the front"


def test_cut_leaving_an_odd_loop():
    ring = [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]]
    f = front_of(ring)
    r = reason(f, (0, 0), Rule.ADD_VERTEX, [1.95, 1.05])  # snaps to (2, 1)
    assert r == "cut would leave a loop with an odd number of edges"
    # Snapping to (2, 2) instead leaves two four-vertex loops, each with a flat corner: no quad.
    r = reason(f, (0, 0), Rule.ADD_VERTEX, [1.95, 1.95])
    assert r == "cut would leave a four-vertex loop that is no quad"


def test_closing_rules_on_a_hexagon():
    # A 2x1 rectangle with six boundary points: type 1 at (0,0) closes with P_r2 = (2, 0)?
    # No: (0,1),(0,0),(1,0),(2,0) is degenerate; at (2,0) the quad (1,0),(2,0),(2,1),(1,1) is
    # a unit square and leaves a square behind.
    f = front_of(grid_rectangle(2, 1))
    v = (0, 2)  # (2, 0)
    cand = rules.propose(f, v, Rule.CLOSE_RIGHT)
    np.testing.assert_allclose(cand.quad, [[1, 0], [2, 0], [2, 1], [1, 1]])
    assert rules.check(f, cand).ok
    rules.apply(f, cand)
    assert len(f.loops) == 1 and len(f.loops[0]) == 4
    last = rules.propose(f, f.reference_vertex(), Rule.CLOSE_LEFT)
    assert rules.check(f, last).ok
    assert rules.junction_angles(f, last) == []
    assert rules.evaluate(f, last)[1] == 1.0
    rules.apply(f, last)
    assert f.done and f.elements_area() == pytest.approx(2.0)


def test_two_vertex_rule_needs_room():
    f = front_of(grid_rectangle(4, 1))
    # A unit parallelogram on (1,0)-(2,0) reaching the top: both corners snap: valid.
    assert reason(f, (0, 1), Rule.ADD_TWO, [2.0, 1.0]) == ""
    # Reaching beyond the top: outside.
    assert reason(f, (0, 1), Rule.ADD_TWO, [2.0, 1.5]) != ""


def test_rule_without_point_is_refused():
    f = front_of(grid_rectangle(4, 4))
    with pytest.raises(ValueError, match="needs a point"):
        rules.propose(f, (0, 0), Rule.ADD_VERTEX)


def test_valence_factor_by_hand():
    """A unit square cut by rule 0 (chain positions 0, 1, 2, a new fourth corner). P_0 (inner,
    closed) has 3 elements and 135 degrees left: 0.5 from regular before (3 + 1.5 - 4), exactly
    regular after (4 elements). The chain's ends have 1 element and 180 degrees: 1 from regular
    before (1 + 2 - 4) and after (2 elements, 90 degrees left: 2 + 1 - 4). So d = -0.5 and the
    factor is exp(0.5 * weight); a new corner does not count."""
    from freemesh.extraction.candidate_kernels import valence_factor

    quad = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    ids = np.array([0, 1, 2, -1])
    pos = np.array([0, 1, 2, -1])
    angles = np.array([np.pi, 0.75 * np.pi, np.pi])
    incident = np.array([1, 3, 1])
    regular = np.array([4, 4, 4])
    got = valence_factor(quad, ids, pos, 3, angles, incident, regular, 0.2)
    assert abs(got - np.exp(0.1)) < 1e-12
    assert valence_factor(quad, ids, pos, 3, angles, incident, regular, 0.0) == 1.0
    # Closing P_0 with only 2 elements instead: 0.5 from regular before (|2 + 1.5 - 4|), 1
    # after (3 elements): d = +0.5.
    incident[1] = 2
    got = valence_factor(quad, ids, pos, 3, angles, incident, regular, 0.2)
    assert abs(got - np.exp(-0.1)) < 1e-12


def test_new_edge_size_factor_by_hand():
    """A 1 x 3 rectangle (edges 1, 3, 1, 3). Cut by rule 1 (chain of four corners) its one new
    edge is the last, 3 long: target 1 -> 3 > 1.5, factor (1.5 * 1 / 3) ** w; target 3 ->
    within the slack, 1; target 6 -> 3 < 6 / 1.5, factor (1.5 * 3 / 6) ** w. By rule 0 (chain
    of three) its new edges are 1 and 3, mean 2: target 1 -> (1.5 / 2) ** w."""
    from freemesh.extraction.candidate_kernels import FRONT_SLACK, new_edge_size_factor

    assert FRONT_SLACK == 1.5
    quad = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 3.0], [0.0, 3.0]])
    assert abs(new_edge_size_factor(quad, 4, 1.0, 1.0) - 0.5) < 1e-12
    assert new_edge_size_factor(quad, 4, 3.0, 2.0) == 1.0
    assert abs(new_edge_size_factor(quad, 4, 6.0, 2.0) - 0.75**2) < 1e-12
    assert abs(new_edge_size_factor(quad, 3, 1.0, 1.0) - 0.75) < 1e-12
    assert new_edge_size_factor(quad, 3, 1.0, 0.0) == 1.0
