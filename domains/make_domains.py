"""Write the project's own domains (native JSON) from their corner points.

Each domain is a polygon given by corners and a target segment length; edges are split evenly so
every boundary segment is close to that length (or, for "uneven", deliberately not). Run
``python domains/make_domains.py`` to regenerate the JSON files next to this script.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent


def polyline(corners, step, uneven=False, counts=None):
    """Points along the closed polygon ``corners``, about ``step`` apart (or ``counts[i]``
    segments on edge ``i``), corners kept."""
    pts = []
    n = len(corners)
    for i, (ax, ay) in enumerate(corners):
        bx, by = corners[(i + 1) % n]
        length = math.hypot(bx - ax, by - ay)
        k = counts[i] if counts else max(1, round(length / step))
        for t in range(k):
            s = t / k
            if uneven:
                s = s**1.6  # segments grow along the edge: uneven distribution
            pts.append([round(ax + (bx - ax) * s, 9), round(ay + (by - ay) * s, 9)])
    return pts


def circle(cx, cy, r, n, clockwise=True):
    pts = [
        [
            round(cx + r * math.cos(2 * math.pi * k / n), 9),
            round(cy + r * math.sin(2 * math.pi * k / n), 9),
        ]
        for k in range(n)
    ]
    return pts[::-1] if clockwise else pts


DOMAINS = {
    # The paper's training plate (Fig. 23a) from its corner points: six segments per side.
    "pentagon": {"outer": polyline([(0, 0), (6, -6), (12, 0), (6, 6), (0, 6)], 0, counts=[6] * 5)},
    # An L-bracket with a bolt hole.
    "bracket": {
        "outer": polyline([(0, 0), (10, 0), (10, 4), (4, 4), (4, 10), (0, 10)], 0.8),
        "holes": [circle(2, 2, 0.9, 12)],
    },
    # Two rooms joined by a narrow neck: a bottleneck.
    "bottleneck": {
        "outer": polyline(
            [
                (0, 0),
                (5, 0),
                (5, 2),
                (7, 2),
                (7, 0),
                (12, 0),
                (12, 6),
                (7, 6),
                (7, 4),
                (5, 4),
                (5, 6),
                (0, 6),
            ],
            0.7,
        )
    },
    # A wedge with a 30-degree tip and a 150-degree corner: sharp angles.
    "wedge": {"outer": polyline([(0, 0), (10, 0), (10, 2.68), (1.34, 5.0)], 0.75)},
    # A plate with uneven segments: graded along every edge.
    "uneven": {"outer": polyline([(0, 0), (9, 0), (9, 7), (0, 7)], 1.0, uneven=True)},
    # A square plate with a centred circular hole.
    "plate_hole": {
        "outer": polyline([(0, 0), (8, 0), (8, 8), (0, 8)], 0.8),
        "holes": [circle(4, 4, 1.6, 16)],
    },
}


def star(n, radius, wobble, seed, step_scale=1.0):
    """A smooth random star-shaped blob: radius modulated by a few low harmonics."""
    import random

    rnd = random.Random(seed)
    harmonics = [(k, rnd.uniform(-wobble, wobble), rnd.uniform(0, 2 * math.pi)) for k in (2, 3, 5)]
    pts = []
    for i in range(n):
        t = 2 * math.pi * i / n
        r = radius * (1 + sum(a * math.cos(k * t + ph) for k, a, ph in harmonics))
        pts.append([round(r * math.cos(t), 9), round(r * math.sin(t), 9)])
    return pts


def gear(teeth, r_in, r_out, per_side):
    corners = []
    for k in range(teeth):
        a0 = 2 * math.pi * k / teeth
        da = 2 * math.pi / teeth
        for frac, r in ((0.0, r_in), (0.15, r_out), (0.5, r_out), (0.65, r_in)):
            a = a0 + frac * da
            corners.append((r * math.cos(a), r * math.sin(a)))
    return polyline(corners, per_side)


DOMAINS.update(
    {
        # Evolution domains: sharp angles, bottlenecks, uneven segments, holes.
        "gear": {"outer": gear(8, 4.0, 5.2, 0.55)},
        "triangle_sharp": {"outer": polyline([(0, 0), (10, 0), (2.2, 4.2)], 0.7)},
        "two_holes": {
            "outer": polyline([(0, 0), (12, 0), (12, 6), (0, 6)], 0.75),
            "holes": [circle(3, 3, 1.2, 12), circle(9, 3, 1.5, 14)],
        },
        "comb": {
            "outer": polyline(
                [
                    (0, 0),
                    (10, 0),
                    (10, 6),
                    (8.5, 6),
                    (8.5, 2.5),
                    (7, 2.5),
                    (7, 6),
                    (5.5, 6),
                    (5.5, 2.5),
                    (4, 2.5),
                    (4, 6),
                    (0, 6),
                ],
                0.6,
            )
        },
        "blob": {"outer": star(60, 5.0, 0.12, seed=1)},
        "annulus": {
            "outer": circle(0, 0, 5.0, 48, clockwise=False),
            "holes": [circle(0, 0, 2.2, 22)],
        },
        # Validation domains (not meshed during evolution): to choose between rounds.
        "val_blob": {"outer": star(52, 4.0, 0.15, seed=7)},
        "val_kite": {"outer": polyline([(0, 0), (8, 1.5), (10, 5), (3, 3)], 0.65)},
        "val_lshape_fine": {
            "outer": polyline(
                [(0, 0), (6, 0), (6, 2), (2, 2), (2, 6), (0, 6)], 0, counts=[12, 4, 4, 4, 2, 12]
            )
        },
        "val_trapezoid": {"outer": polyline([(0, 0), (9, 0), (7, 4), (2, 4)], 0.8, uneven=True)},
    }
)


def graded(corners, first, last):
    """Points along a closed polygon whose segments grow geometrically along the boundary from
    about ``first`` to about ``last`` (a mesh size that changes by ``last / first``); corners
    kept."""
    edges = [(corners[k], corners[(k + 1) % len(corners)]) for k in range(len(corners))]
    starts = [0.0]
    for a, b in edges:
        starts.append(starts[-1] + math.dist(a, b))
    perimeter = starts[-1]
    marks, step = [0.0], first
    growth = 1.0 + (last - first) / perimeter  # sum of the steps = the perimeter
    while marks[-1] + step < perimeter - 0.5 * step:
        marks.append(marks[-1] + step)
        step *= growth
    # corners are nodes: each mark closer than half a step to a corner moves onto it
    for corner in starts[1:-1]:
        k = min(range(len(marks)), key=lambda j: abs(marks[j] - corner))
        marks[k] = corner
    pts, i = [], 0
    for m in sorted(set(marks)):
        while i + 1 < len(edges) and m >= starts[i + 1]:
            i += 1
        (ax, ay), (bx, by) = edges[i]
        u = (m - starts[i]) / (starts[i + 1] - starts[i])
        pts.append([round(ax + (bx - ax) * u, 9), round(ay + (by - ay) * u, 9)])
    return pts


# Held-out domains of the paper's size (90-360 boundary points, many layers of elements),
# never meshed in training or evolution: they choose the round that ships and are the
# project's part of the evaluation.
DOMAINS.update(
    {
        "val_channel": {
            "outer": polyline(
                [
                    (0, 0),
                    (8, 0),
                    (8, 3),
                    (14, 3),
                    (14, 0),
                    (22, 0),
                    (22, 8),
                    (14, 8),
                    (14, 4),
                    (8, 4),
                    (8, 8),
                    (0, 8),
                ],
                0.5,
            )
        },
        "val_gear12": {"outer": gear(12, 6.0, 7.4, 0.45)},
        "val_plate_holes": {
            "outer": polyline([(0, 0), (20, 0), (20, 12), (0, 12)], 0.6),
            "holes": [circle(5, 6, 2.0, 22), circle(12, 4, 1.4, 16), circle(15, 8.5, 1.6, 18)],
        },
        "val_graded": {"outer": graded([(0, 0), (16, 0), (16, 8), (0, 8)], 0.25, 1.6)},
        "val_wedge_sharp": {"outer": polyline([(0, 0), (14, 0), (14, 1.9), (0.6, 3.7)], 0.35)},
        "val_strip": {"outer": polyline([(0, 0), (30, 0), (30, 2), (0, 2)], 0.5)},
        "val_blob_large": {"outer": star(150, 9.0, 0.14, seed=11)},
        "val_bracket_holes": {
            "outer": polyline([(0, 0), (14, 0), (14, 5), (5, 5), (5, 14), (0, 14)], 0.5),
            "holes": [
                circle(2.5, 2.5, 1.2, 16),
                circle(10, 2.5, 1.0, 14),
                circle(2.5, 10, 1.0, 14),
            ],
        },
        "val_cross": {
            "outer": polyline(
                [
                    (4, 0),
                    (8, 0),
                    (8, 4),
                    (12, 4),
                    (12, 8),
                    (8, 8),
                    (8, 12),
                    (4, 12),
                    (4, 8),
                    (0, 8),
                    (0, 4),
                    (4, 4),
                ],
                0.5,
            )
        },
        "val_annulus_fine": {
            "outer": circle(0, 0, 8.0, 96, clockwise=False),
            "holes": [circle(1.0, 0.5, 3.0, 40)],
        },
    }
)


def arc(cx, cy, r, a0, a1, n):
    """``n`` segments along the arc from angle ``a0`` to ``a1`` (degrees), start included, end
    not (the next piece starts there)."""
    return [
        [
            round(cx + r * math.cos(math.radians(a0 + (a1 - a0) * k / n)), 9),
            round(cy + r * math.sin(math.radians(a0 + (a1 - a0) * k / n)), 9),
        ]
        for k in range(n)
    ]


def clustered(corners, counts):
    """Like :func:`polyline` with ``counts`` segments per edge, clustered towards both corners of
    every edge by a cosine law (the segment next to a corner is about a tenth of the middle
    one): very uneven spacing with corners kept."""
    pts = []
    n = len(corners)
    for i, (ax, ay) in enumerate(corners):
        bx, by = corners[(i + 1) % n]
        for t in range(counts[i]):
            s = 0.5 * (1 - math.cos(math.pi * t / counts[i]))
            pts.append([round(ax + (bx - ax) * s, 9), round(ay + (by - ay) * s, 9)])
    return pts


def path(points, step):
    """Points along the open polyline ``points`` about ``step`` apart, its last point left out
    (the next piece of the boundary starts there)."""
    out = []
    for (ax, ay), (bx, by) in itertools.pairwise(points):
        k = max(1, round(math.hypot(bx - ax, by - ay) / step))
        for t in range(k):
            out.append([round(ax + (bx - ax) * t / k, 9), round(ay + (by - ay) * t / k, 9)])
    return out


# Test domains: never meshed in training or evolution and not used to choose the round that
# ships (issue 9), only evaluated: holes, narrow channels, gear teeth, graded and very uneven
# spacing, sharp wedges, long thin strips, curved strips.
DOMAINS.update(
    {
        "test_gear_fine": {"outer": gear(18, 7.0, 8.2, 0.3)},
        "test_manifold": {
            "outer": polyline([(0, 0), (24, 0), (24, 10), (0, 10)], 0.5),
            "holes": [
                circle(3, 5, 1.8, 22),
                circle(8.5, 3, 1.0, 14),
                circle(8.5, 7.2, 1.2, 16),
                circle(14, 5, 2.4, 30),
                circle(20, 5, 1.5, 18),
            ],
        },
        "test_serpentine": {
            "outer": polyline(
                [
                    (0, 0),
                    (12, 0),
                    (12, 5),
                    (2, 5),
                    (2, 6),
                    (12, 6),
                    (12, 11),
                    (0, 11),
                    (0, 10),
                    (11, 10),
                    (11, 7),
                    (1, 7),
                    (1, 4),
                    (11, 4),
                    (11, 1),
                    (0, 1),
                ],
                0.25,
            )
        },
        "test_graded_l": {
            "outer": graded([(0, 0), (20, 0), (20, 6), (6, 6), (6, 20), (0, 20)], 0.2, 2.3)
        },
        "test_clustered_hex": {
            "outer": clustered(
                [(4, 0), (12, 0), (16, 6), (12, 12), (4, 12), (0, 6)], [16, 14, 14, 16, 14, 14]
            )
        },
        "test_needle_wedge": {"outer": polyline([(0, 0), (16, 1.2), (16, 3.6), (0, 0.2)], 0.4)},
        "test_thin_strip": {"outer": polyline([(0, 0), (40, 0), (40, 1), (0, 1)], 0.25)},
        "test_curved_strip": {
            "outer": arc(0, 0, 10, 0, 150, 78)
            + path([(-8.660254038, 5.0), (-7.361215932, 4.25)], 0.35)
            + arc(0, 0, 8.5, 150, 0, 66)
            + path([(8.5, 0.0), (10.0, 0.0)], 0.35)
        },
        "test_keyhole": {
            "outer": arc(0, 0, 4, -70, 250, 65)
            + path(
                [
                    (-1.368080573, -3.758770483),
                    (-1.368080573, -9),
                    (1.368080573, -9),
                    (1.368080573, -3.758770483),
                ],
                0.4,
            )
        },
        "test_star_holes": {
            "outer": star(120, 8.0, 0.18, seed=23),
            "holes": [circle(-3, 0.5, 1.4, 16), circle(3, -0.5, 1.8, 20)],
        },
        "test_tee": {
            "outer": polyline(
                [(0, 8), (0, 6), (5.4, 6), (5.4, 0), (6.6, 0), (6.6, 6), (12, 6), (12, 8)], 0.3
            )
        },
        "test_notched_plate": {
            "outer": polyline(
                [(0, 0), (10, 0), (10, 4), (6, 4.6), (10, 5.2), (10, 10), (0, 10)], 0.45
            ),
            "holes": [circle(3.5, 6.5, 1.5, 20)],
        },
    }
)


def main() -> None:
    for name, spec in DOMAINS.items():
        data = {"name": name, **spec}
        (HERE / f"{name}.json").write_text(json.dumps(data) + "\n")
        print(name, len(spec["outer"]), [len(h) for h in spec.get("holes", [])])


if __name__ == "__main__":
    main()
