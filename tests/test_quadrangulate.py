"""The closure that always exists: :func:`quadrangulate_loop` meshes any even simple loop.

Every result is checked here independently of the module's own final check: strictly convex
CCW quads (``convex_mask`` with the sine bound), the exact area, the loop's edges exactly the
boundary edges, every interior edge shared by two quads, new points strictly inside, no overlap
(shapely), and the same answer twice. Hand-made loops cover the shapes stuck fronts take;
hypothesis draws random stars with sharp spikes, polyomino outlines, loops with tenfold uneven
edges and skinny strips.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from freemesh.extraction.quadrangulate import _assess, quadrangulate_loop
from freemesh.geom import planar
from freemesh.geom.quality import element_quality

MIN_SINE = 0.05


def check_closure(loop: np.ndarray, min_sine: float = MIN_SINE, size: float | None = None):
    """Mesh ``loop`` and assert every promised property; returns ``(new, quads, quality)``."""
    loop = np.asarray(loop, dtype=np.float64)
    new, quads = quadrangulate_loop(loop, size=size, min_sine=min_sine)
    n = len(loop)
    assert new.dtype == np.float64 and new.ndim == 2 and new.shape[1] == 2
    assert quads.dtype == np.int64 and quads.ndim == 2 and quads.shape[1] == 4
    xy = np.concatenate([loop, new])
    assert np.array_equal(np.unique(quads), np.arange(len(xy)))  # every point in some quad
    corners = xy[quads]
    assert planar.convex_mask(corners, min_sine).all()
    centre = loop.mean(axis=0)  # far from the origin the shoelace sums would cancel to noise
    areas = planar.polygon_areas(corners - centre)
    assert (areas > 0).all()  # counter-clockwise
    assert math.isclose(areas.sum(), planar.signed_area(loop - centre), rel_tol=1e-9)
    directed = Counter(
        (int(a), int(b)) for q in quads for a, b in zip(q, np.roll(q, -1), strict=True)
    )
    assert max(directed.values()) == 1  # no edge used twice the same way: no overlap
    boundary = {e for e in directed if (e[1], e[0]) not in directed}
    assert boundary == {(i, (i + 1) % n) for i in range(n)}  # the loop's edges, as they are
    undirected = Counter(tuple(sorted(e)) for e in directed)
    assert all(
        c == 2 for e, c in undirected.items() if e not in {tuple(sorted(b)) for b in boundary}
    )
    region = shapely.Polygon(loop)
    assert all(region.contains(shapely.Point(p)) for p in new)  # strictly inside
    tiles = shapely.union_all([shapely.Polygon(c) for c in corners])
    assert math.isclose(tiles.area, region.area, rel_tol=1e-9)
    assert region.symmetric_difference(tiles).area <= 1e-9 * region.area
    again_new, again_quads = quadrangulate_loop(loop, size=size, min_sine=min_sine)
    assert np.array_equal(again_new, new) and np.array_equal(again_quads, quads)
    return new, quads, element_quality(corners)


def corner_too_sharp(loop: np.ndarray, min_sine: float = MIN_SINE) -> bool:
    theta = planar.interior_angles(np.asarray(loop, dtype=np.float64))
    return bool(np.any((theta < math.pi / 2) & (np.sin(theta) <= min_sine)))


def lattice_outline(ring: np.ndarray) -> np.ndarray:
    """A rectilinear ring with a vertex at every lattice point along it, made CCW."""
    pts = []
    for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
        k = round(float(np.abs(b - a).sum()))
        pts.extend(a + (b - a) * t / k for t in range(k))
    out = np.asarray(pts, dtype=np.float64)
    return out if planar.signed_area(out) > 0 else out[::-1].copy()


def subdivided(corners: np.ndarray, spacing: list[float]) -> np.ndarray:
    """Each edge of ``corners`` split into equal parts of about its ``spacing``; even count."""
    pts = []
    for a, b, h in zip(corners, np.roll(corners, -1, axis=0), spacing, strict=True):
        k = max(1, round(float(np.linalg.norm(b - a)) / h))
        pts.extend(a + (b - a) * t / k for t in range(k))
    out = np.asarray(pts, dtype=np.float64)
    if len(out) % 2:  # split the longest segment: no all-quad mesh of an odd loop exists
        i = int(np.argmax(np.linalg.norm(np.roll(out, -1, axis=0) - out, axis=1)))
        out = np.insert(out, i + 1, 0.5 * (out[i] + out[(i + 1) % len(out)]), axis=0)
    return out


# ---------------------------------------------------------------------------------------------
# Hand-made loops


def test_a_square_is_one_quad():
    new, quads, _ = check_closure(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    assert len(new) == 0 and len(quads) == 1


def test_a_convex_hexagon_is_split_without_new_points():
    t = np.arange(6) * np.pi / 3
    new, quads, q = check_closure(np.c_[np.cos(t), np.sin(t)])
    assert len(new) == 0 and len(quads) == 2 and q.min() > 0.6


def test_an_l_shaped_hexagon():
    new, quads, _ = check_closure(np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float))
    assert len(quads) >= 2


def test_a_reflex_dart_needs_points_inside():
    dart = np.array([[0, 0], [2, 1], [0, 2], [0.6, 1]], float)
    assert planar.signed_area(dart) > 0 and not planar.convex_mask(dart[None])[0]
    new, quads, _ = check_closure(dart)
    assert len(new) > 0 and len(quads) > 1


def test_a_four_loop_with_a_straight_corner():
    new, quads, _ = check_closure(np.array([[0, 0], [1, 0], [2, 0], [1, 1.5]], float))
    assert len(new) > 0


def test_an_arrow():
    arrow = np.array([[0, 0.3], [1, 0.3], [2, 0.3], [2, 0], [3, 0.5], [2, 1], [2, 0.7], [0, 0.7]])
    check_closure(arrow.astype(float))


def test_a_thin_strip_becomes_a_row_of_squares():
    bottom = [[x, 0.0] for x in range(11)]
    top = [[x, 2.0] for x in range(10, -1, -1)]
    strip = np.array(bottom + [[10.0, 1.0]] + top + [[0.0, 1.0]])
    assert len(strip) == 24
    _, quads, q = check_closure(strip)
    assert len(quads) == 20 and q.min() > 0.9


def test_a_star_with_sharp_spikes():
    t = np.arange(24) * 2 * np.pi / 24
    r = np.where(np.arange(24) % 2, 0.2, 1.0)
    _, _, q = check_closure(np.c_[r * np.cos(t), r * np.sin(t)])
    assert q.min() > 0.0


def test_a_comb():
    cells = [(x, 0) for x in range(7)] + [(x, y) for x in (0, 2, 4, 6) for y in (1, 2, 3)]
    comb = shapely.union_all([shapely.box(i, j, i + 1, j + 1) for i, j in cells])
    _, _, q = check_closure(lattice_outline(np.asarray(comb.exterior.coords)[:-1]))
    assert q.mean() > 0.9


def test_collinear_vertices_and_a_one_to_three_transition():
    bottom = [[x, 0.0] for x in np.arange(0, 3.01, 0.5)]
    top = [[x, 1.0] for x in np.arange(3, -0.01, -0.5)]
    check_closure(np.array(bottom + top))
    check_closure(np.array([[0, 0], [3, 0], [3, 1], [2, 1], [1, 1], [0, 1]], float))


def test_size_sets_the_element_size():
    square = subdivided(np.array([[0, 0], [4, 0], [4, 4], [0, 4]], float), [1.0] * 4)
    _, coarse, _ = check_closure(square)
    _, fine, _ = check_closure(square, size=0.5)
    assert 12 <= len(coarse) <= 24 and len(fine) > 1.5 * len(coarse)


def test_a_long_loop_and_a_stricter_sine_bound():
    t = np.arange(120) * 2 * np.pi / 120
    _, quads, q = check_closure(np.c_[4 * np.cos(t), np.sin(t)])
    assert len(quads) > 200 and q.mean() > 0.8
    t = np.arange(16) * 2 * np.pi / 16
    r = np.where(np.arange(16) % 2, 0.5, 1.0)
    check_closure(np.c_[r * np.cos(t), r * np.sin(t)] + [1e4, -2e4], min_sine=0.3)


SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
BAD_LOOPS = {
    "odd": np.array([[0, 0], [1, 0], [1, 1], [0.5, 1.5], [0, 1]], float),
    "too few": SQUARE[:2],
    "clockwise": SQUARE[::-1].copy(),
    "self-crossing": np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float),
    "repeated point": np.array([[0, 0], [1, 0], [1, 0], [1, 1], [0.5, 1.5], [0, 1]], float),
    "not finite": np.array([[0, 0], [1, 0], [np.nan, 1], [0, 1]], float),
    "wrong shape": np.zeros((4, 3)),
    # a spike of about 1 degree: with a sine bound of 0.05 no quad corner can fill it
    "needle": np.array(
        [[0, 0], [0.5, 0], [1, 0], [1, 1], [0.52, 1], [0.51, 2], [0.5, 1], [0, 1]], float
    ),
}


@pytest.mark.parametrize("name", list(BAD_LOOPS))
def test_bad_loops_are_refused(name):
    with pytest.raises(ValueError):
        quadrangulate_loop(BAD_LOOPS[name])


def test_a_bad_size_is_refused():
    for size in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            quadrangulate_loop(SQUARE, size=size)


def test_the_fast_assessment_matches_the_geometry_kernel():
    quads = np.random.default_rng(3).normal(size=(5000, 4, 2))
    ok, q, sine = _assess(quads, MIN_SINE)
    assert np.array_equal(ok, planar.convex_mask(quads, MIN_SINE))
    assert np.allclose(q, element_quality(quads), atol=1e-12)
    assert np.array_equal(ok, sine > MIN_SINE)


# ---------------------------------------------------------------------------------------------
# Random loops

SETTINGS = settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.filter_too_much]
)


@st.composite
def spiky_stars(draw) -> np.ndarray:
    """Star-shaped: jittered angles, radii 0.05-1 (sharp spikes and deep notches), anywhere."""
    n = 2 * draw(st.integers(2, 20))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    t = (np.arange(n) + rng.uniform(0.0, 0.9, n)) * (2 * np.pi / n)
    r = rng.uniform(0.05, 1.0, n)
    scale = 10 ** draw(st.floats(-1.0, 1.0))
    return np.c_[r * np.cos(t), r * np.sin(t)] * scale + rng.uniform(-1e3, 1e3, 2)


@st.composite
def polyominoes(draw) -> np.ndarray:
    """The outline of a random-walk polyomino, a vertex at every lattice point."""
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    cells, x, y = {(0, 0)}, 0, 0
    for _ in range(draw(st.integers(2, 40))):
        dx, dy = [(1, 0), (-1, 0), (0, 1), (0, -1)][rng.integers(4)]
        x, y = x + dx, y + dy
        cells.add((x, y))
    union = shapely.union_all([shapely.box(i, j, i + 1, j + 1) for i, j in cells])
    assume(union.geom_type == "Polygon")
    ring = lattice_outline(np.asarray(union.exterior.coords)[:-1])
    assume(shapely.LinearRing(ring).is_simple)  # cells touching at a corner pinch it
    return ring


@st.composite
def uneven_loops(draw) -> np.ndarray:
    """A convex or star-shaped polygon of 3-8 corners, each side with its own spacing (tenfold
    range)."""
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    m = int(rng.integers(3, 9))
    t = (np.arange(m) + rng.uniform(0.0, 0.8, m)) * (2 * np.pi / m)
    r = rng.uniform(0.4, 1.0, m) if draw(st.booleans()) else np.ones(m)
    base = rng.uniform(0.05, 0.15)
    return subdivided(np.c_[r * np.cos(t), r * np.sin(t)], list(base * 10 ** rng.uniform(0, 1, m)))


@st.composite
def skinny_loops(draw) -> np.ndarray:
    """A thin strip, straight or bent, aspect up to 100."""
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    length, width = rng.uniform(2.0, 8.0), rng.uniform(0.08, 0.6)
    xs = np.linspace(0.0, length, int(rng.integers(2, 6)))
    line = shapely.LineString(np.c_[xs, rng.uniform(-1, 1, len(xs)) * rng.uniform(0, 1.5)])
    strip = line.buffer(width / 2, cap_style="flat", join_style="mitre", mitre_limit=3)
    assume(strip.geom_type == "Polygon" and strip.is_valid)
    corners = np.asarray(strip.exterior.coords)[:-1]
    corners = corners if planar.signed_area(corners) > 0 else corners[::-1].copy()
    loop = subdivided(corners, [rng.uniform(0.1, 0.5)] * len(corners))
    # Simple as quadrangulate_loop sees it, moved to its centroid: a strip end subdivided into
    # points collinear to 1e-9 can cross itself by round-off there and not here (CI found one).
    assume(not planar.ring_self_crossings(loop))
    assume(not planar.ring_self_crossings(loop - loop.mean(axis=0)))
    return loop


@pytest.mark.parametrize("loops", [spiky_stars, polyominoes, uneven_loops, skinny_loops])
def test_random_loops_close(loops):
    @SETTINGS
    @given(loops())
    def closes(loop):
        if corner_too_sharp(loop):
            with pytest.raises(ValueError):
                quadrangulate_loop(loop, min_sine=MIN_SINE)
        else:
            check_closure(loop)

    closes()
