"""Sizes that mean what they say (issue 18 item 2): with a size a polygon's outline is resampled
along its own path, corners (turns above the feature angle) kept, thin parts smaller; without
one, a very uneven spacing gets a warning that suggests a size."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon, box

import freemesh
from freemesh.api import as_domain
from freemesh.cli import main
from freemesh.geom.discretise import FEATURE_ANGLE, Sizing
from freemesh.geom.mesh import boundary_node_mask


def _boundary(mesh) -> np.ndarray:
    return mesh.nodes[boundary_node_mask(len(mesh.nodes), mesh.quads, mesh.triangles)]


def _extent(poly) -> float:
    x0, y0, x1, y1 = poly.bounds
    return math.hypot(x1 - x0, y1 - y0)


def _turns(ring: np.ndarray) -> np.ndarray:
    u = ring - np.roll(ring, 1, axis=0)
    v = np.roll(ring, -1, axis=0) - ring
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    return np.degrees(np.abs(np.arctan2(cross, (u * v).sum(axis=1))))


def _nodes(domain) -> set[tuple[float, float]]:
    return {tuple(p) for r in domain.rings for p in r.tolist()}


def _check_sized_mesh(poly, size: float, low: float = 0.6, high: float = 1.6):
    mesh = freemesh.mesh(poly, size=size)
    ratio = len(mesh.quads) / (poly.area / size**2)
    assert low <= ratio <= high, ratio
    assert len(mesh.triangles) == 0
    off = shapely.distance(shapely.points(_boundary(mesh)), poly.boundary).max()
    assert off <= 1e-9 * _extent(poly)
    return mesh


def test_disc_with_a_hole_meshes_at_its_size():
    disc = Point(0, 0).buffer(10, 64).difference(Point(3, 1).buffer(3, 64))
    # 1.64 with the issue-20 policy (1.37 when issue 18 measured it): expert iteration makes
    # the elements of each round a little smaller than the size field asks (its note)
    mesh = _check_sized_mesh(disc, 1.0, high=1.7)
    assert mesh.quality()["min_scaled_jacobian"] > 0.3


def test_corners_above_the_feature_angle_are_kept_exactly():
    # An L of 200 points a side apart: the six corners turn by 90 degrees.
    corners = [(0, 0), (20, 0), (20, 8), (8, 8), (8, 20), (0, 20)]
    ring = np.concatenate(
        [
            np.linspace(a, b, 40, endpoint=False)
            for a, b in zip(corners, corners[1:] + corners[:1], strict=True)
        ]
    )
    poly = Polygon(ring)
    given_corners = {tuple(p) for p in ring[_turns(ring) > FEATURE_ANGLE].tolist()}
    assert len(given_corners) == 6
    domain = as_domain(poly, Sizing(1.0))
    assert given_corners <= _nodes(domain)
    assert sum(len(r) for r in domain.rings) < len(ring)  # the other points are not all kept
    mesh = _check_sized_mesh(poly, 1.0)
    assert given_corners <= {tuple(p) for p in mesh.nodes.tolist()}


def test_a_square_given_by_400_points_is_resampled_by_hand():
    """100 points a side, size 1 and 3: nodes at the corners exactly, and spacing side /
    round(side / size) along each side."""
    side = 10.0
    t = np.arange(100) * side / 100
    ring = np.concatenate(
        [
            np.c_[t, 0 * t],
            np.c_[side + 0 * t, t],
            np.c_[side - t, side + 0 * t],
            np.c_[0 * t, side - t],
        ]
    )
    poly = Polygon(ring)
    for size, n in ((1.0, 10), (3.0, 3)):
        (nodes,) = as_domain(poly, Sizing(size)).rings
        assert len(nodes) == 4 * n
        for c in ((0, 0), (side, 0), (side, side), (0, side)):
            assert (nodes == c).all(axis=1).sum() == 1
        steps = np.linalg.norm(np.roll(nodes, -1, axis=0) - nodes, axis=1)
        np.testing.assert_allclose(steps, side / n, rtol=1e-12)
    mesh = freemesh.mesh(poly, size=1.0)
    assert len(mesh.quads) == 100 and len(mesh.triangles) == 0


def test_outlines_of_ten_thousand_points():
    circle = Point(0, 0).buffer(10, 2500)  # 10,000 points
    assert shapely.get_num_coordinates(circle) > 10_000
    _check_sized_mesh(circle, 1.0)
    t = np.linspace(0.0, 2 * np.pi, 12_000, endpoint=False)
    r = 100 * (1 + 0.08 * np.sin(7 * t) + 0.05 * np.sin(13 * t + 1))
    wavy = Polygon(np.c_[r * np.cos(t), r * np.sin(t)])
    _check_sized_mesh(wavy, 10.0)


def test_a_thin_neck_gets_smaller_elements_and_meshes():
    neck = shapely.union_all([box(0, 0, 10, 10), box(10, 4.8, 16, 5.2), box(16, 0, 26, 10)])
    domain = as_domain(neck, Sizing(1.0))
    (ring,) = domain.rings
    mid = 0.5 * (ring + np.roll(ring, -1, axis=0))
    steps = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1)
    in_neck = (mid[:, 0] > 11) & (mid[:, 0] < 15)
    assert in_neck.any() and steps[in_neck].max() < 0.6
    assert steps[~in_neck].max() > 0.9
    mesh = freemesh.mesh(neck, size=1.0)
    assert len(mesh.triangles) == 0 and len(mesh.quads) > 0
    assert abs(mesh.area() - neck.area) < 1e-9 * neck.area


def test_keep_points_keeps_every_given_point():
    poly = Point(0, 0).buffer(5, 16)  # 64 points 0.5 apart
    ring = np.asarray(poly.exterior.coords)[:-1]
    kept = as_domain(poly, Sizing(1.0, keep_points=True))
    assert {tuple(p) for p in ring.tolist()} <= _nodes(kept)
    assert len(_nodes(as_domain(poly, Sizing(2.0)))) < len(ring)
    mesh = freemesh.mesh(poly, size=2.0, keep_points=True)
    assert {tuple(p) for p in ring.tolist()} <= {tuple(p) for p in mesh.nodes.tolist()}


def test_options_of_resampling_need_a_size():
    poly = box(0, 0, 4, 4)
    for kw in ({"keep_points": True}, {"feature_angle": 20.0}):
        with pytest.raises(freemesh.InputError, match="need a size"):
            freemesh.mesh(poly, **kw)
    with pytest.raises(freemesh.InputError, match="feature-angle"):
        freemesh.mesh(poly, size=1.0, feature_angle=200.0)


UNEVEN = [[0, 0], [40, 0], [40, 5], [35, 5], [30, 5], [25, 5], [20, 5], [15, 5], [10, 5], [0, 5]]


def test_without_a_size_an_uneven_spacing_is_warned_about_with_a_size(tmp_path, capsys):
    poly = Polygon(UNEVEN)
    mesh = freemesh.mesh(poly)
    (w,) = [w for w in mesh.meta["warnings"] if "--size" in w]
    suggested = float(re.search(r"--size ([0-9.e+-]+)", w).group(1))
    assert 0 < suggested < 40
    path = tmp_path / "uneven.json"
    path.write_text(json.dumps(UNEVEN))
    assert main(["check", str(path)]) == 0
    out, err = capsys.readouterr()
    assert "warning:" in err and "--size" in err
    (line,) = [x for x in out.splitlines() if x.startswith("suggested size:")]
    assert float(re.search(r"--size ([0-9.e+-]+)", line).group(1)) == suggested
    # An even spacing: no warning, a suggestion all the same.
    path.write_text(json.dumps([[0, 0], [4, 0], [4, 4], [0, 4]]))
    assert main(["check", str(path)]) == 0
    out, err = capsys.readouterr()
    assert err == "" and "suggested size: --size" in out


@st.composite
def star_polygons(draw):
    """Star-shaped polygons of 5-9 corners with every edge at least 2 long, then each edge
    densely resampled (the points between corners turn by nothing)."""
    n = draw(st.integers(5, 9))
    gaps = draw(st.lists(st.floats(0.5, 1.5), min_size=n, max_size=n))
    angles = np.cumsum(gaps) / np.sum(gaps) * 2 * np.pi
    radii = np.array(draw(st.lists(st.floats(6.0, 20.0), min_size=n, max_size=n)))
    corners = np.c_[radii * np.cos(angles), radii * np.sin(angles)]
    edges = np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1)
    if edges.min() < 2.0:
        corners = corners * (2.0 / edges.min())
    per = draw(st.integers(3, 30))
    ring = np.concatenate(
        [
            np.linspace(a, b, per, endpoint=False)
            for a, b in zip(corners, np.roll(corners, -1, 0), strict=True)
        ]
    )
    return ring, corners


@settings(max_examples=25, deadline=None)
@given(star_polygons(), st.floats(0.3, 2.0))
def test_resampled_nodes_lie_on_the_outline_and_corners_are_kept(star, size):
    ring, given_corners = star
    poly = Polygon(ring)
    assert poly.is_valid
    domain = as_domain(poly, Sizing(size))
    nodes = np.concatenate(domain.rings)
    assert shapely.distance(shapely.points(nodes), poly.boundary).max() <= 1e-9 * _extent(poly)
    # Corners whose two edges are at least a size long turn by as much over the size.
    edges = np.linalg.norm(np.roll(given_corners, -1, axis=0) - given_corners, axis=1)
    long_both = (edges >= size) & (np.roll(edges, 1) >= size)
    corners = given_corners[(_turns(given_corners) > FEATURE_ANGLE) & long_both]
    assert {tuple(p) for p in corners.tolist()} <= {tuple(p) for p in nodes.tolist()}
    assert domain.n_boundary_edges % 2 == 0
    steps = np.linalg.norm(np.roll(nodes, -1, axis=0) - nodes, axis=1)
    assert steps.max() <= 1.5 * size * (1 + 1e-9)
