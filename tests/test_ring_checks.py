"""Boundary validation in O(n log^2 n) (geom/ring_checks.py) against the pairwise definitions
of geom/planar.py, the limits of geom/domain.py, and the noding of geom/regions.py at scale."""

from __future__ import annotations

import math
import time
import warnings
from unittest.mock import patch

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from freemesh.errors import DomainError
from freemesh.geom import domain, planar, ring_checks
from freemesh.geom.domain import MAX_BOUNDARY_POINTS, MAX_COORDINATE, parse_domain
from freemesh.geom.regions import _insert_on_edges, conforming_regions

SQUARE4 = [[0, 0], [4, 0], [4, 4], [0, 4]]


def refused(data, match: str) -> str:
    with pytest.raises(DomainError, match=match) as info:
        parse_domain(data)
    assert "\n" not in str(info.value)
    return str(info.value)


def first_along(pairs: list[tuple[int, int]]) -> tuple[int, int] | None:
    """The pair :func:`ring_checks.self_crossing` names: the first met walking the ring."""
    return min(pairs, key=lambda p: (p[1], p[0])) if pairs else None


# ---------------------------------------------------------------------------------------------
# Hand-computable cases


def test_bow_tie():
    ring = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], dtype=float)
    assert ring_checks.self_crossing(ring) == (0, 2)
    assert ring_checks.any_meeting([ring])
    msg = refused(ring.tolist(), "intersects itself")
    assert msg == "outer ring intersects itself: segment 0-1 meets segment 2-3 near (0.5, 0.5)"


def test_hole_touching_the_outer_ring_at_one_point():
    hole = [[2, 0], [3, 1], [2, 2], [1, 1]]  # its first vertex lies on the outer's bottom edge
    assert ring_checks.first_edge_meeting(np.array(hole, float), np.array(SQUARE4, float)) == (
        0,
        0,
    )
    refused(
        {"outer": SQUARE4, "holes": [hole]},
        r"^hole 0 crosses or touches the outer ring near \(2, 0\)$",
    )


def test_hole_outside_and_hole_around_the_outer_ring():
    refused(
        {"outer": SQUARE4, "holes": [[[5, 5], [5, 6], [6, 6], [6, 5]]]},
        r"^hole 0 lies outside the outer ring \(point 0: 5, 5\)$",
    )
    around = [[-1, -1], [-1, 5], [5, 5], [5, -1]]
    refused({"outer": SQUARE4, "holes": [around]}, "hole 0 lies outside the outer ring")


def test_nested_holes_and_touching_holes():
    big = [[1, 1], [1, 3], [3, 3], [3, 1]]
    small = [[1.5, 1.5], [1.5, 2], [2, 2], [2, 1.5]]
    refused(
        {"outer": SQUARE4, "holes": [small, big]},
        r"^holes 0 and 1 overlap \(one lies inside the other\)$",
    )
    touching = [[3, 1.5], [3.5, 2], [3.7, 1.5], [3.5, 1]]  # a vertex on big's right side
    refused({"outer": SQUARE4, "holes": [big, touching]}, r"^holes 0 and 1 cross or touch$")


def test_the_first_hole_with_a_problem_is_named():
    ok = [[0.5, 0.5], [0.5, 1], [1, 1], [1, 0.5]]
    outside = [[5, 5], [5, 6], [6, 6], [6, 5]]
    a = [[2, 2], [2, 3], [3, 3], [3, 2]]
    b = [[3, 2], [3.5, 2.5], [3.7, 2.2], [3.5, 2]]  # shares a vertex with a
    refused({"outer": SQUARE4, "holes": [ok, a, b, outside]}, "^holes 1 and 2 cross or touch$")
    refused({"outer": SQUARE4, "holes": [ok, outside, a, b]}, "^hole 1 lies outside")


def test_fold_back_along_the_next_edge():
    # Up a spike to (2, 6) and back down to (2, 5): edges 3 and 4 overlap along x = 2.
    ring = [[0, 0], [4, 0], [4, 4], [2, 4], [2, 6], [2, 5]]
    assert ring_checks.fold_backs(np.array(ring, float)).tolist() == [3]
    refused(ring, "^outer ring intersects itself: segment 3-4 meets segment 4-5 near")
    # Off the line by a rounding error is a fold-back all the same (relative 1e-14).
    nearly = [[0, 0], [4, 0], [4, 4], [2, 4], [2, 6], [2 + 1e-15, 5]]
    refused(nearly, "segment 3-4 meets segment 4-5")


def test_slit_walked_down_and_partly_back():
    ring = [[0, 0], [4, 0], [4, 4], [2, 4], [2, 2], [2, 3], [0, 4]]
    old = planar.ring_self_crossings(np.array(ring, float))
    assert (3, 4) in old and (3, 5) in old  # the fold, and the slit touching its own side
    assert ring_checks.self_crossing(np.array(ring, float)) == (3, 4)
    refused(ring, "segment 3-4 meets segment 4-5")


def test_zero_area_and_collinear_rings():
    refused([[0, 0], [1, 0], [2, 0], [3, 0]], "segment 0-1 meets segment 3-0")
    assert ring_checks.self_crossing(np.array([[0, 0], [2, 0], [1, 0]], float)) == (0, 1)


def test_touching_without_crossing_counts():
    # Vertex 4 lies on edge 1-2 (x = 4): a touch, not a crossing.
    ring = [[0, 0], [4, 0], [4, 4], [2, 4], [4, 2], [0, 4]]
    assert planar.ring_self_crossings(np.array(ring, float)) == [(1, 3), (1, 4)]
    assert ring_checks.self_crossing(np.array(ring, float)) == (1, 3)


def test_vertical_edges_on_one_line():
    ring = [[0, 0], [2, 0], [2, 3], [1, 3], [1, 1], [1.5, 1], [1.5, 2], [1, 2.5], [1, 0.5]]
    expected = first_along(planar.ring_self_crossings(np.array(ring, float)))
    assert expected is not None
    assert ring_checks.self_crossing(np.array(ring, float)) == expected


# ---------------------------------------------------------------------------------------------
# The same answers as the pairwise definitions

small_rings = st.lists(
    st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=3, max_size=12, unique=True
).map(lambda pts: np.array(pts, dtype=float))


@settings(max_examples=400, deadline=None)
@given(ring=small_rings, probe=st.sampled_from([1, 2, 3, 4096]))
def test_self_crossing_agrees_with_the_pairwise_test(ring, probe):
    old = planar.ring_self_crossings(ring)
    with patch.object(ring_checks, "_FIRST_PROBE", probe):  # the prefix searches too
        assert ring_checks.self_crossing(ring) == first_along(old)
        assert ring_checks.any_meeting([ring]) == bool(old)
        assert ring_checks.self_crossing_rings([ring, ring + 10.0]).tolist() == [bool(old)] * 2


@settings(max_examples=300, deadline=None)
@given(a=small_rings, b=small_rings, probe=st.sampled_from([1, 4096]))
def test_two_rings_agree_with_the_pairwise_test(a, b, probe):
    if planar.ring_self_crossings(a) or planar.ring_self_crossings(b):
        return
    old = planar.ring_crossings(a, b)
    with patch.object(ring_checks, "_FIRST_PROBE", probe):
        assert ring_checks.first_edge_meeting(a, b) == (old[0] if old else None)
        assert ring_checks.any_meeting([a, b]) == bool(old)
        assert (ring_checks.first_ring_meeting(a, [b]) is not None) == bool(old)


@settings(max_examples=150, deadline=None)
@given(
    n=st.integers(8, 400),
    seed=st.integers(0, 2**32 - 1),
    moved=st.integers(0, 3),
    scale=st.floats(1e-3, 1e3),
)
def test_float_star_polygons_agree_with_the_pairwise_test(n, seed, moved, scale):
    """Star polygons of random spikes (every edge's bounding box overlapping many others), a
    few points thrown anywhere to make crossings."""
    rng = np.random.default_rng(seed)
    t = (np.arange(n) + rng.uniform(0.0, 0.9, n)) * (2 * np.pi / n)
    r = rng.uniform(0.3, 1.0, n)
    ring = np.c_[r * np.cos(t), r * np.sin(t)] * scale
    ring[rng.integers(0, n, moved)] = rng.uniform(-1, 1, (moved, 2)) * scale
    if domain._repeated_pairs(ring):
        return
    old = planar.ring_self_crossings(ring)
    assert ring_checks.self_crossing(ring) == first_along(old)


def _pairwise_validate(outer: np.ndarray, holes: list[np.ndarray]) -> str | None:
    """The checks of domain._validate written with the pairwise planar functions, in the same
    order: the reference the sweep must reproduce (holes given clockwise, so that no ring is
    reversed before the hole checks)."""
    rings = [("outer ring", outer)] + [(f"hole {k}", h) for k, h in enumerate(holes)]
    for what, ring in rings:
        if domain._repeated_pairs(ring):
            return f"{what} visits the same point twice"
        pair = first_along(planar.ring_self_crossings(ring))
        if pair:
            n = len(ring)
            return (
                f"{what} intersects itself: segment {pair[0]}-{(pair[0] + 1) % n} meets "
                f"segment {pair[1]}-{(pair[1] + 1) % n}"
            )
        if abs(planar.signed_area(ring)) <= 1e-12 * float(np.ptp(ring, axis=0).max()) ** 2:
            return f"{what} encloses zero area"
    for k, hole in enumerate(holes):
        hits = planar.ring_crossings(hole, outer)
        if hits:
            near = domain._fmt(hole[hits[0][0]])
            return f"hole {k} crosses or touches the outer ring near ({near})"
        outside = ~planar.points_in_ring(hole, outer)
        if outside.any():
            return f"hole {k} lies outside the outer ring (point {int(np.argmax(outside))}"
        for m in range(k):
            if planar.ring_crossings(hole, holes[m]):
                return f"holes {m} and {k} cross or touch"
            if (
                planar.points_in_ring(hole[:1], holes[m])[0]
                or planar.points_in_ring(holes[m][:1], hole)[0]
            ):
                return f"holes {m} and {k} overlap"
    return None


boxes = st.tuples(st.integers(0, 10), st.integers(0, 10), st.integers(1, 4), st.integers(1, 4))


@settings(max_examples=300, deadline=None)
@given(
    outer=st.one_of(st.just(np.array([[0, 0], [12, 0], [12, 12], [0, 12]])), small_rings),
    holes=st.lists(st.one_of(boxes, small_rings), max_size=5),
    probe=st.sampled_from([1, 4096]),
)
def test_domain_validation_agrees_with_the_pairwise_checks(outer, holes, probe):
    rings = []
    for h in holes:
        if isinstance(h, tuple):
            x, y, w, v = h
            ring = np.array([[x, y], [x, y + v], [x + w, y + v], [x + w, y]], dtype=float)
        else:
            ring = h
        if planar.signed_area(ring) > 0:
            ring = ring[::-1].copy()
        rings.append(ring)
    outer = np.array(outer, dtype=float)
    expected = _pairwise_validate(outer, rings)
    with patch.object(ring_checks, "_FIRST_PROBE", probe):
        try:
            domain._validate(outer, rings)
            got = None
        except DomainError as exc:
            got = str(exc)
    if expected is None:
        assert got is None
    else:
        assert got is not None and got.startswith(expected)


def _drop_duplicates_loop(points: np.ndarray, tol: float) -> np.ndarray:
    """The loop that domain._drop_duplicates replaced: a point goes when it lies within tol of
    the last point kept; then trailing points within tol of the first."""
    keep = np.ones(len(points), dtype=bool)
    last = 0
    for i in range(1, len(points)):
        if np.linalg.norm(points[i] - points[last]) <= tol:
            keep[i] = False
        else:
            last = i
    while keep.sum() > 1:
        j = int(np.flatnonzero(keep)[-1])
        if np.linalg.norm(points[j] - points[0]) <= tol:
            keep[j] = False
        else:
            break
    return keep


@settings(max_examples=300, deadline=None)
@given(
    steps=st.lists(
        st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.booleans()),
        min_size=4,
        max_size=80,
    )
)
def test_duplicates_dropped_as_the_loop_did(steps):
    """Random walks of steps around the tolerance (a point within tol of a dropped one but
    not of the last kept one, and back): the vectorised pass keeps exactly what the loop did."""
    pts = np.cumsum([[x, y] if big else [x * 1e-3, y * 1e-3] for x, y, big in steps], axis=0)
    pts = np.vstack([pts, pts[:1] + 1e-4])  # a closing near-repeat
    diag = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    if diag == 0.0:
        return
    fraction = 1.0 / diag  # tolerance 1 in absolute terms
    keep = _drop_duplicates_loop(pts, fraction * diag)
    if keep.sum() < 4:
        with pytest.raises(DomainError, match="distinct points"):
            domain._drop_duplicates(pts, "boundary", [], fraction)
        return
    assert np.array_equal(domain._drop_duplicates(pts, "boundary", [], fraction), pts[keep])


# ---------------------------------------------------------------------------------------------
# Size and magnitude


def _star(n: int, seed: int = 5) -> np.ndarray:
    """A star polygon of random spikes (geom/generate.py's kind), n points."""
    rng = np.random.default_rng(seed)
    t = (np.arange(n) + rng.uniform(0.0, 0.9, n)) * (2 * np.pi / n)
    r = rng.uniform(0.3, 1.0, n)
    return np.c_[r * np.cos(t), r * np.sin(t)] * 10


def test_a_100k_point_star_is_validated_in_bounded_time():
    """The hardest kind for bounding-box methods (GEOS's is_simple takes 15 s on it); CPU time,
    measured loosely (benchmarks/boundary_checks.py measures the target)."""
    ring = _star(100_000)
    start = time.process_time()
    d = parse_domain(ring.tolist())
    assert time.process_time() - start < 20.0
    assert len(d.outer) == 100_000
    crossed = ring.copy()
    crossed[99_990] = -crossed[99_990] * 2  # far outside across the star: crosses its spikes
    start = time.process_time()
    refused(crossed.tolist(), "outer ring intersects itself: .* meets segment 99989-99990 near")
    assert time.process_time() - start < 20.0


@pytest.mark.parametrize("big", [1e308, -1e308, 1.5e150])
def test_huge_coordinates_are_refused_naming_the_point(big):
    square = [[0, 0], [1, 0], [1, big], [0, 1]]
    with warnings.catch_warnings(), np.errstate(over="raise", invalid="raise", divide="raise"):
        warnings.simplefilter("error")
        msg = refused(square, "too large")
    assert msg.startswith("boundary point 2 has a coordinate too large")
    assert f"exceeds {MAX_COORDINATE:g} in magnitude" in msg


def test_the_1e308_square_is_refused_for_its_size_not_for_duplicates():
    square = [[-1e308, -1e308], [1e308, -1e308], [1e308, 1e308], [-1e308, 1e308]]
    with warnings.catch_warnings(), np.errstate(over="raise", invalid="raise", divide="raise"):
        warnings.simplefilter("error")
        msg = refused(square, "boundary point 0 has a coordinate too large")
    assert "distinct" not in msg


def test_coordinates_at_the_limit_are_valid_without_overflow():
    c = MAX_COORDINATE
    data = {
        "outer": [[-c, -c], [c, -c], [c, c], [-c, c]],
        "holes": [[[-c / 2, -c / 2], [-c / 2, c / 2], [c / 2, c / 2], [c / 2, -c / 2]]],
    }
    with warnings.catch_warnings(), np.errstate(over="raise", invalid="raise", divide="raise"):
        warnings.simplefilter("error")
        d = parse_domain(data)
        assert math.isfinite(d.area) and d.area > 0
        assert np.isfinite(d.segment_lengths()).all()


def test_rings_too_small_to_measure_are_refused():
    tiny = [[0, 0], [1e-300, 0], [1e-300, 1e-300], [0, 1e-300]]
    refused(tiny, r"^boundary spans only 1e-300")
    refused([[0, 0]] * 4, "has 1 distinct points")  # one point: the count says it best
    assert parse_domain([[0, 0], [1e-140, 0], [1e-140, 1e-140], [0, 1e-140]]).area > 0


def test_too_many_points_are_refused_before_any_work():
    pts = [[0.0, 0.0]] * (MAX_BOUNDARY_POINTS + 1)  # one list, many references: cheap
    start = time.process_time()
    msg = refused(pts, "boundary has 500,001 points; more than 500,000 is refused")
    assert time.process_time() - start < 1.0
    assert msg == "the boundary has 500,001 points; more than 500,000 is refused"
    ring = [[0.0, 0.0]] * 1_500_000
    refused({"outer": ring, "holes": [ring]}, "3,000,000 points")


def test_many_nested_holes_are_refused_without_listing_every_pair():
    holes = [
        (np.array([[-1, -1], [-1, 1], [1, 1], [1, -1]]) * (1 + k / 2000)).tolist()
        for k in range(3000)
    ]
    outer = [[-5, -5], [5, -5], [5, 5], [-5, 5]]
    refused({"outer": outer, "holes": holes}, r"^holes 0 and 1 overlap")


# ---------------------------------------------------------------------------------------------
# Regions


def _interleaved_regions(n: int) -> list:
    """Two squares side by side whose shared side carries n points of one and n - 1 others
    of the other, interleaved: every one a T-junction to insert."""
    ys = np.linspace(0.0, 1.0, n + 1)
    a = [[0.0, 0.0]] + [[1.0, y] for y in ys[:-1]] + [[1.0, 1.0], [0.0, 1.0]]
    mids = (ys[:-1] + ys[1:]) / 2
    b = [[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]] + [[1.0, y] for y in mids[::-1]]
    return [("A", [[np.array(a)]]), ("B", [[np.array(b)]])]


def test_regions_sharing_a_long_border_are_noded_in_bounded_time():
    n = 20_000
    start = time.process_time()
    rs = conforming_regions("two", _interleaved_regions(n))
    assert time.process_time() - start < 20.0
    border = [
        {p for p in map(tuple, part.outer.tolist()) if p[0] == 1.0 and 0.0 < p[1] < 1.0}
        for part in rs.parts
    ]
    assert border[0] == border[1] and len(border[0]) >= 2 * n - 1


def test_points_on_edges_are_inserted_in_order_along_them():
    points = np.array([[0, 0], [4, 0], [4, 4], [3, 0], [1, 0], [2, 0], [2, 1e-9], [5, 5]], float)
    out = _insert_on_edges(np.array([0, 1, 2]), points, 1e-6)
    assert out.tolist() == [0, 4, 5, 6, 3, 1, 2]  # (2, 1e-9) within tol: after (2, 0) by index
