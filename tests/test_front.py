"""The front: angles, neighbours, cut-off by each rule, splitting, and hole bridging."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from shapes import L_SHAPE, grid_rectangle, square_with_hole

from freemesh.extraction import rules
from freemesh.extraction.front import Front
from freemesh.extraction.rules import Rule
from freemesh.geom import planar


def coords(front, loop=0):
    return [tuple(p) for p in front.loops[loop].pts.tolist()]


def test_angles_and_reference_vertex_on_an_l_shape():
    front = Front.from_rings([L_SHAPE])
    np.testing.assert_allclose(np.degrees(front.loops[0].angles), [90, 90, 90, 270, 90, 90])
    assert front.reference_vertex() == (0, 0)
    assert front.reference_vertex(exclude={(0, 0), (0, 1)}) == (0, 2)
    assert front.neighbours((0, 0)).tolist() == [4, 5, 0, 1, 2]


def test_slit_end_reads_full_turn():
    ring = np.array([[0, 0], [2, 0], [2, 2], [1, 2], [1, 1], [1, 2], [0, 2]], float)
    ang = np.degrees(planar.interior_angles(ring))
    assert ang[4] == pytest.approx(360.0)


def test_strip_is_meshed_by_type0_with_snapping():
    front = Front.from_rings([grid_rectangle(4, 1)])
    while not front.done:
        v = front.reference_vertex()
        p = front.nodes[front.neighbours(v, 1)]
        cand = rules.propose(front, v, Rule.ADD_VERTEX, p[0] + p[2] - p[1])
        if len(front.loops[v[0]]) == 4:
            cand = rules.propose(front, v, Rule.CLOSE_RIGHT)
        assert rules.check(front, cand).ok
        rules.apply(front, cand)
    assert len(front.elements) == 4
    assert front.n_nodes == 10  # every new point snapped to an existing vertex
    assert front.elements_area() == pytest.approx(4.0)


def test_each_rule_updates_the_loop():
    ring = grid_rectangle(3, 3)  # 12 vertices, (0, 0) first
    # type 0 at the corner: P_l1 = (0,1), P_r1 = (1,0), new point (1,1).
    f = Front.from_rings([ring])
    c = rules.propose(f, (0, 0), Rule.ADD_VERTEX, np.array([1.0, 1.0]))
    assert rules.check(f, c).ok
    rules.apply(f, c)
    assert len(f.loops[0]) == 12 and (0.0, 0.0) not in coords(f) and (1.0, 1.0) in coords(f)
    assert f.elements[0] == (11, 0, 1, 12)
    # type 1 then closes with P_r2 at the new corner (1, 1): its angle is 270, so use (2,0).
    f = Front.from_rings([ring])
    f.cut((0, 0), 1, 1, [np.array([1.0, 1.0])])
    v = (0, coords(f).index((2.0, 0.0)))  # a 90-degree corner? no: 180; check rule geometry
    c = rules.propose(f, (0, coords(f).index((1.0, 1.0))), Rule.CLOSE_LEFT)
    assert c.quad.shape == (4, 2)
    del v
    # type 2 at (3,0): quad (1,0), (2,0), (3,0), (3,1) is degenerate (collinear): refused.
    f = Front.from_rings([ring])
    c = rules.propose(f, (0, 3), Rule.CLOSE_LEFT)
    assert not rules.check(f, c).ok
    # The two-vertex rule on the edge (1,0)-(2,0): a unit square above it.
    f = Front.from_rings([grid_rectangle(3, 2)])
    c = rules.propose(f, (0, 1), Rule.ADD_TWO, np.array([2.0, 0.9]))
    assert rules.check(f, c).ok
    rules.apply(f, c)
    assert len(f.loops[0]) == 12 and f.n_nodes == 12
    assert f.area() == pytest.approx(6.0 - 0.9)


def test_element_touching_the_front_elsewhere_splits_the_region():
    f = Front.from_rings([grid_rectangle(4, 1)])  # (0,0)..(4,0),(4,1)..(0,1)
    c = rules.propose(f, (0, 2), Rule.ADD_TWO, np.array([3.0, 1.0]))  # both corners snap
    assert c.other_ids == (6, 7)
    assert rules.check(f, c).ok
    rules.apply(f, c)
    assert sorted(len(lp) for lp in f.loops) == [4, 6]
    assert sum(lp.area for lp in f.loops) == pytest.approx(3.0)
    assert all(lp.area > 0 for lp in f.loops)


def test_hole_is_bridged_into_one_loop():
    outer, hole = square_with_hole(8, 0.25)
    f = Front.from_rings([outer, hole])
    assert len(f.loops) == 1
    lp = f.loops[0]
    assert lp.area == pytest.approx(64 - 4)
    # The shortest bridge is 3 long between unit-spaced points: 3 segments, 2 new nodes, and
    # the loop walks it twice (both ends appear twice).
    assert f.n_nodes == 32 + 8 + 2
    assert len(lp) == 32 + 8 + 2 + 2 * 2
    bridge = f.nodes[40:42]
    assert planar.points_in_ring(bridge, outer).all()
    assert not planar.points_in_ring(bridge, hole[::-1]).any()


def test_two_holes_are_both_bridged():
    outer = grid_rectangle(12, 6)
    h1 = (grid_rectangle(2, 2) + np.array([2.0, 2.0]))[::-1]
    h2 = (grid_rectangle(2, 2) + np.array([8.0, 2.0]))[::-1]
    f = Front.from_rings([outer, h1, h2])
    assert len(f.loops) == 1
    assert f.loops[0].area == pytest.approx(72 - 8)


def test_copy_is_independent():
    f = Front.from_rings([grid_rectangle(3, 3)])
    g = f.copy()
    rules.apply(g, rules.propose(g, (0, 0), Rule.ADD_VERTEX, np.array([1.0, 1.0])))
    assert len(f.elements) == 0 and len(g.elements) == 1
    assert f.area() == pytest.approx(9.0)


def test_undo_restores_the_front_exactly():
    f = Front.from_rings([grid_rectangle(5, 1)])
    before = [lp.ids.tolist() for lp in f.loops], f.n_nodes
    c1 = rules.propose(f, (0, 0), Rule.ADD_VERTEX, np.array([0.9, 0.6]))  # a new node
    assert rules.check(f, c1).ok and c1.other_ids == (None,)
    rules.apply(f, c1)
    v = (0, coords(f).index((2.0, 0.0)))
    c2 = rules.propose(f, v, Rule.ADD_TWO, np.array([3.0, 1.0]))  # snaps to (3,1), (2,1)
    assert rules.check(f, c2).ok
    rules.apply(f, c2)
    assert len(f.loops) == 2 and f.n_nodes == 13
    last = f.elements[-1]
    assert f.undo() == last
    f.undo()
    assert ([lp.ids.tolist() for lp in f.loops], f.n_nodes) == before
    assert f.elements == [] and not f.can_undo()


def test_absorb_gives_an_element_back_to_the_region():
    f = Front.from_rings([grid_rectangle(3, 1)])  # (0,0)..(3,0),(3,1)..(0,1): 8 vertices
    c = rules.propose(f, (0, 0), Rule.ADD_VERTEX, np.array([1.0, 1.0]))  # snaps: a unit square
    rules.apply(f, c)
    assert len(f.loops[0]) == 6 and f.area() == pytest.approx(2.0)
    assert f.absorb(0)
    assert f.elements == [] and f.area() == pytest.approx(3.0)
    assert sorted(f.loops[0].ids.tolist()) == list(range(8))
    assert not f.can_undo()


def test_joined_loops_and_spliced_angles_equal_a_fresh_computation(monkeypatch):
    """Through a whole meshing (cuts, splits, closures, absorbs, undo), the loops joined end to
    end and the angles a cut splices from the old loop equal those computed from scratch."""
    from freemesh.extraction import kernels
    from freemesh.extraction.mesher import MesherConfig, mesh_domain
    from freemesh.extraction.policy import GeometricPolicy
    from freemesh.io.domain_files import load_domain

    seen = {"joined": 0, "angles": 0}
    joined, cut = Front.joined, Front.cut

    def checked_joined(self):
        angles, ids, starts = joined(self)
        assert np.array_equal(angles, np.concatenate([lp.angles for lp in self.loops]))
        assert np.array_equal(ids, np.concatenate([lp.ids for lp in self.loops]))
        assert np.array_equal(starts, np.cumsum([0] + [len(lp) for lp in self.loops]))
        seen["joined"] += 1
        return angles, ids, starts

    def checked_cut(self, *args):
        out = cut(self, *args)
        for lp in self.loops:
            if lp._angles is not None:
                assert np.array_equal(lp._angles, kernels.loop_angles(lp.pts))
                seen["angles"] += 1
        return out

    monkeypatch.setattr(Front, "joined", checked_joined)
    monkeypatch.setattr(Front, "cut", checked_cut)
    from freemesh.geom.generate import refine

    domains = Path(__file__).resolve().parents[1] / "domains"
    for name in ("plate_hole", "bottleneck"):  # refined: fronts meet in many places
        domain = refine(load_domain(domains / f"{name}.json"), 3)
        mesh_domain(domain, GeometricPolicy(), MesherConfig())
    assert seen["joined"] > 50 and seen["angles"] > 1000


def test_incident_counts_follow_every_change_of_the_elements(monkeypatch):
    """Through whole meshings (cuts, undo, absorbs, closures, quadrangulation), ``incident``
    equals a count of the elements' corners at every cut, and ``regular`` holds 4 inside and
    the domain's quarter turns at boundary nodes."""
    from freemesh.extraction.mesher import MesherConfig, mesh_domain
    from freemesh.extraction.policy import GeometricPolicy
    from freemesh.geom.generate import refine
    from freemesh.io.domain_files import load_domain

    cut, seen = Front.cut, {"cuts": 0}

    def checked_cut(self, *args):
        corners = np.asarray(self.elements, dtype=np.int64).reshape(-1)
        counted = np.bincount(corners, minlength=self.n_nodes)
        assert np.array_equal(self.incident[: len(counted)], counted)
        assert not self.incident[len(counted) : self.n_nodes].any()
        assert (self.regular[self.n_boundary_nodes : self.n_nodes] == 4).all()
        seen["cuts"] += 1
        return cut(self, *args)

    monkeypatch.setattr(Front, "cut", checked_cut)
    domains = Path(__file__).resolve().parents[1] / "domains"
    for name in ("plate_hole", "bottleneck"):
        domain = refine(load_domain(domains / f"{name}.json"), 2)
        mesh_domain(domain, GeometricPolicy(), MesherConfig())
    assert seen["cuts"] > 200
    # A square's corners want one element each, its edge midpoints two.
    square = Front.from_rings([np.array([[0, 0], [1, 0], [2, 0], [2, 2], [0, 2]], float)])
    assert square.regular[:5].tolist() == [1, 2, 1, 1, 1]
