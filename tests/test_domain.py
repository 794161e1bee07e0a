"""Loading, cleaning and validating domains (CONTRACTS.md "Domain files" and "Bad input")."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from shapes import grid_rectangle, square_with_hole

from freemesh.geom import planar
from freemesh.geom.domain import DomainError, parse_domain
from freemesh.io.domain_files import load_domain


def write(tmp_path, data, name="d.json"):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else json.dumps(data))
    return p


def test_point_list_is_oriented_ccw_and_kept_exactly():
    ring = grid_rectangle(4, 2)[::-1]  # clockwise input
    d = parse_domain(ring.tolist())
    assert planar.signed_area(d.outer) > 0
    assert {tuple(p) for p in d.outer.tolist()} == {tuple(p) for p in ring.tolist()}
    assert d.warnings == ()
    assert d.area == pytest.approx(8.0)


def test_native_object_with_hole_orients_hole_clockwise():
    outer, hole = square_with_hole()
    d = parse_domain({"name": "sq", "outer": outer.tolist(), "holes": [hole[::-1].tolist()]})
    assert d.name == "sq"
    assert planar.signed_area(d.holes[0]) < 0
    assert d.area == pytest.approx(64 - 4)
    assert d.n_boundary_edges % 2 == 0


def test_consecutive_duplicates_are_dropped_with_a_warning():
    ring = grid_rectangle(2, 2).tolist()
    ring.insert(3, list(ring[2]))
    ring.append(list(ring[0]))  # closing repeat
    d = parse_domain(ring)
    assert len(d.outer) == 8
    assert any("dropped 2 point" in w for w in d.warnings)


def test_odd_boundary_split_or_refused():
    ring = [[0, 0], [2, 0], [2, 1], [1, 1.5], [0, 1]]
    d = parse_domain(ring)
    assert len(d.outer) == 6
    assert any("odd" in w and "midpoint" in w for w in d.warnings)
    # The longest segment was split: its midpoint is a new node, every given point is kept.
    assert [1.0, 0.0] in d.outer.tolist()
    with pytest.raises(DomainError, match="odd number"):
        parse_domain(ring, odd_boundary="error")


def test_cut_line_walked_twice_is_split_into_outer_and_hole():
    outer = grid_rectangle(6, 6)  # CCW, 24 points, (0,0) first
    hole = (grid_rectangle(2, 2) + 2.0)[::-1]  # CW, 8 points, starts at (2,2)
    # outer ... (0,0) -> cut (1,1) -> hole start (2,2) ... hole ... (2,2) -> (1,1) -> (0,0) ...
    cut = [[1.0, 1.0]]
    loop = [outer[0].tolist(), *cut, *hole.tolist(), hole[0].tolist(), *cut, *outer.tolist()]
    d = parse_domain(loop)
    assert len(d.outer) == 24 and len(d.holes) == 1 and len(d.holes[0]) == 8
    assert d.area == pytest.approx(36 - 4)
    assert any("cut line" in w and "1 interior cut-line point" in w for w in d.warnings)


def test_paper_d8_has_a_hole_and_d7_a_duplicate(paper_domains):
    d8 = load_domain(paper_domains / "D8.json")
    assert len(d8.holes) == 1 and len(d8.holes[0]) == 54
    assert len(d8.outer) == 183 + 1  # plus the parity midpoint
    d7 = load_domain(paper_domains / "D7.json")
    assert any("dropped 1 point" in w for w in d7.warnings)
    for i in range(1, 11):
        d = load_domain(paper_domains / f"D{i}.json")
        assert d.n_boundary_edges % 2 == 0


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("{not json", "is not JSON"),
        ("42", "not a JSON int"),
        ('{"outer": [[0,0],[1,0],[1,1]]}', "has 3 points"),
        ("[[0,0],[1,0],[1,1],[0,1],[0.5]]", "point 4 is not a pair of numbers"),
        ('[[0,0],[1,0],[1,1],[0,"a"]]', "point 3 is not a pair"),
        ("[[0,0],[1,0],[1,1],[0,NaN]]", "point 3 has a non-finite coordinate"),
        ("[[0,0],[1,0],[1,1],[0,Infinity]]", "non-finite"),
        ("[[0,0],[1,1],[1,0],[0,1]]", "intersects itself: segment 0-1 meets segment 2-3"),
        ("[[0,0],[1,0],[2,0],[3,0]]", "zero area|intersects itself"),
        (
            '{"outer": [[0,0],[1,0],[1,1],[0,1]], "holes": [[[5,5],[6,5],[6,6],[5,6]]]}',
            "hole 0 lies outside",
        ),
        (
            '{"outer": [[0,0],[4,0],[4,4],[0,4]], "holes": [[[3,1],[5,1],[5,2],[3,2]]]}',
            "hole 0 crosses",
        ),
        (
            '{"outer": [[0,0],[4,0],[4,4],[0,4]], "holes": [[[1,1],[3,1],[3,3],[1,3]],'
            "[[1.5,1.5],[2.5,1.5],[2.5,2.5],[1.5,2.5]]]}",
            "overlap",
        ),
        ('{"outer": [[0,0],[1,0],[1,1],[0,1]], "hole": []}', "unknown key 'hole'"),
        ('{"holes": []}', "no 'outer' ring"),
        ("[[0,0],[2,0],[2,2],[1,1],[0,2],[1,1]]", "same point twice|touches itself"),
    ],
)
def test_bad_input_is_refused_with_one_line(tmp_path, content, match):
    with pytest.raises(DomainError, match=match) as info:
        load_domain(write(tmp_path, content))
    assert "\n" not in str(info.value)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(DomainError, match="does not exist"):
        load_domain(tmp_path / "nope.json")
    with pytest.raises(DomainError, match="is a directory"):
        load_domain(tmp_path)


def test_duplicates_tolerance_is_relative():
    big = (grid_rectangle(2, 2) * 1e6).tolist()
    big.insert(1, [big[0][0] + 1.0, big[0][1]])  # 1e-6 of the size: a duplicate
    assert len(parse_domain(big).outer) == 8
    small = (grid_rectangle(2, 2) * 1e-6).tolist()
    assert len(parse_domain(small).outer) == 8
    assert math.isclose(parse_domain(small).area, 4e-12)


def test_boundary_points_kept_bit_for_bit():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 2 * np.pi, 40))
    ring = np.c_[np.cos(t), np.sin(t)] * rng.uniform(0.8, 1.2, (40, 1)) * 123.456
    d = parse_domain(ring.tolist())
    assert sorted(map(tuple, d.outer.tolist())) == sorted(map(tuple, ring.tolist()))


def test_collinear_segments_apart_do_not_cross():
    """Rounding makes the orientation signs of collinear segments noise; two segments on one
    line with a gap between them must not count as crossing (a boundary along a cut line that
    passes a hole has such pairs)."""
    from freemesh.geom.planar import segments_cross

    rng = np.random.default_rng(7)
    p = rng.uniform(-1, 1, (20_000, 2))
    d = rng.normal(size=(20_000, 2))
    t = np.sort(rng.uniform(0, 1, (20_000, 4)), axis=1)
    a, b, c, e = (p + t[:, k, None] * d for k in range(4))
    assert not segments_cross(a, b, c, e).any()
