"""Sizes that mean what they say: quads per ``area / size^2`` on a dozen shapes meshed at a size.

Each shape is a shapely polygon with points far closer than the size (buffers, a circle of
10,000 points, noisy coastline-like outlines of 10,000+ points, a pixel staircase) or with
parts thinner than it (a thin wedge, a neck, a hole next to the outer ring). Per shape: the
quads, the ratio ``quads / (area / size^2)`` (about 1 is what ``--size`` promises), the
boundary nodes' largest distance to the given outline (they must lie on it), the area change
relative to the given area, the worst quad's scaled Jacobian, the seconds of loading
(resampling) and of meshing. ``--keep-points`` meshes every
shape with every given point a node, as before resampling.

    python benchmarks/sizing.py [--keep-points] [--only NAME ...] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPoint, Point, Polygon, box

import freemesh
from freemesh.api import as_domain
from freemesh.geom.discretise import Sizing
from freemesh.geom.mesh import boundary_node_mask


def fractal_coast(levels: int, seed: int, corners: int = 12, jag: float = 0.22) -> Polygon:
    """A coastline-like outline: a regular polygon of radius 100 whose every edge is split at a
    midpoint pushed sideways by a random fraction (``jag`` times a normal draw, clipped) of its
    length, ``levels`` times over (``corners * 2**levels`` points), so that bays and headlands
    of every scale appear with slopes of order one, as on a real coast. Where a level's new
    edges would cross, the pushes of the midpoints involved are halved (to none at worst, the
    previous level's outline, which is simple) until nothing crosses."""
    rng = np.random.default_rng(seed)
    t = np.arange(corners) * 2 * np.pi / corners
    ring = 100 * np.c_[np.cos(t), np.sin(t)]
    for _ in range(levels):
        nxt = np.roll(ring, -1, axis=0)
        d = nxt - ring
        normal = np.c_[-d[:, 1], d[:, 0]]
        push = np.clip(rng.normal(0.0, jag, len(ring)), -2 * jag, 2 * jag)
        while True:
            mid = 0.5 * (ring + nxt) + push[:, None] * normal
            new = np.stack((ring, mid), axis=1).reshape(-1, 2)
            bad = _crossing_segments(new)
            if not len(bad):
                break
            push[bad // 2] *= 0.5  # segments 2i and 2i + 1 end at midpoint i
            push[np.abs(push) < 1e-3] = 0.0
        ring = new
    return Polygon(ring)


def _crossing_segments(ring: np.ndarray) -> np.ndarray:
    """Indices ``i`` of the segments ``ring[i] -> ring[i + 1]`` that meet a segment other than
    their two neighbours."""
    n = len(ring)
    lines = shapely.linestrings(np.stack((ring, np.roll(ring, -1, axis=0)), axis=1))
    p, q = shapely.STRtree(lines).query(lines, predicate="intersects")
    gap = np.abs(p - q)
    bad = (gap != 0) & (gap != 1) & (gap != n - 1)
    return np.unique(np.concatenate((p[bad], q[bad])))


def spiky_outline(n: int, seed: int, roughness: float = 0.35) -> Polygon:
    """An outline of ``n`` points whose radius ``r(theta)`` has random harmonics of amplitude
    ``1 / k``: star-shaped, so simple, but with slopes of about 13, a fur of thin spikes (a
    thin-parts case rather than a coastline)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    k = np.arange(1, n // 8)
    amp = roughness / k * rng.normal(size=len(k))
    phase = rng.uniform(0, 2 * np.pi, len(k))
    r = np.ones(n)
    for a, f, p in zip(amp, k, phase, strict=True):
        r += a * np.cos(f * t + p)
    r = 100 * np.maximum(r, 0.05)
    return Polygon(np.c_[r * np.cos(t), r * np.sin(t)])


def wavy_outline(n: int = 12_000) -> Polygon:
    """A smooth wavy outline densely sampled: radius ``100 (1 + 0.08 sin 7t + 0.05 sin(13t + 1))``
    at ``n`` points (waves several sizes long, points a hundredth of a size apart)."""
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = 100 * (1 + 0.08 * np.sin(7 * t) + 0.05 * np.sin(13 * t + 1))
    return Polygon(np.c_[r * np.cos(t), r * np.sin(t)])


def staircase_disc(radius: float = 20.0, pixel: float = 0.25) -> Polygon:
    """A disc as a scanned image gives it: the union of the pixels whose centre lies inside,
    an outline of axis-parallel steps (every vertex turns by 90 degrees)."""
    n = math.ceil(radius / pixel)
    c = (np.arange(-n, n) + 0.5) * pixel
    x, y = np.meshgrid(c, c)
    inside = np.hypot(x, y) <= radius
    cells = [box(a - pixel / 2, b - pixel / 2, a + pixel / 2, b + pixel / 2)
             for a, b in zip(x[inside], y[inside], strict=True)]  # fmt: skip
    return shapely.union_all(cells).simplify(0.0)


def star(spikes: int = 10, inner: float = 4.0, outer: float = 10.0) -> Polygon:
    t = np.arange(2 * spikes) * np.pi / spikes
    r = np.where(np.arange(2 * spikes) % 2 == 0, outer, inner)
    return Polygon(np.c_[r * np.cos(t), r * np.sin(t)])


def shapes() -> dict[str, tuple[Polygon, float]]:
    """The shapes and their sizes."""
    disc = Point(0, 0).buffer(10, 64).difference(Point(3, 1).buffer(3, 64))
    neck = shapely.union_all([box(0, 0, 10, 10), box(10, 4.8, 16, 5.2), box(16, 0, 26, 10)])
    near = box(0, 0, 20, 20).difference(Point(10, 3.3).buffer(3, 64))  # 0.3 from the edge
    blob = shapely.union_all(
        [Point(p).buffer(r, 32) for p, r in (((0, 0), 6), ((7, 2), 4), ((3, 8), 5), ((-6, 5), 3))]
    )
    capsule = LineString([(0, 0), (30, 0), (30, 12)]).buffer(3, 32)
    wedge = Polygon([(0, 0), (40, 0), (40 * math.cos(0.1), 40 * math.sin(0.1))])
    square40 = Polygon(
        [(i, 0) for i in range(40)] + [(40, i) for i in range(40)]
        + [(40 - i, 40) for i in range(40)] + [(0, 40 - i) for i in range(40)]
    )  # fmt: skip
    annulus = Point(0, 0).buffer(10, 128).difference(Point(0, 0).buffer(9.5, 128))
    scatter = MultiPoint(np.random.default_rng(3).uniform(0, 30, (40, 2))).buffer(3, 16)
    coast = fractal_coast(10, 1)  # 12,288 points
    coast2 = fractal_coast(12, 7)  # 49,152 points
    spiky = spiky_outline(12_000, 1)
    out = {
        "disc-with-hole": (disc, 1.0),
        "circle-10k": (Point(0, 0).buffer(10, 2500), 1.0),  # 10,000 points
        "capsule-buffer": (capsule, 1.0),
        "blob-of-buffers": (blob, 0.8),
        "scatter-buffers": (scatter, 1.0),
        "star-10": (star(), 0.8),
        "thin-wedge-5.7deg": (wedge, 1.0),
        "thin-neck": (neck, 1.0),
        "hole-near-edge": (near, 1.0),
        "thin-annulus": (annulus, 1.0),
        "square-40-per-side": (square40, 2.5),
        "staircase-disc": (staircase_disc(), 1.5),
        "wavy-12k": (wavy_outline(), 7.0),
        "coast-12k": (coast, math.sqrt(coast.area) / 25),
        "coast-49k": (coast2, math.sqrt(coast2.area) / 25),
        "spiky-12k": (spiky, math.sqrt(spiky.area) / 25),
    }
    return {k: v for k, v in out.items() if not v[0].is_empty}


def run(name: str, poly: Polygon, size: float, keep_points: bool) -> dict:
    t0 = time.perf_counter()
    sizing = Sizing(size, keep_points=keep_points)
    domain = as_domain(poly, sizing)
    t1 = time.perf_counter()
    mesh = freemesh.mesh(domain_source(poly), size=size, keep_points=keep_points)
    t2 = time.perf_counter()
    boundary = mesh.nodes[boundary_node_mask(len(mesh.nodes), mesh.quads, mesh.triangles)]
    off = shapely.distance(shapely.points(boundary), poly.boundary).max()
    target = poly.area / size**2
    return {
        "shape": name,
        "points": int(shapely.get_num_coordinates(poly)),
        "size": size,
        "area/size^2": target,
        "boundary nodes": int(domain.n_boundary_edges),
        "quads": len(mesh.quads),
        "triangles": len(mesh.triangles),
        "ratio": len(mesh.quads) / target,
        "off outline": float(off),
        "area change": abs(mesh.area() - poly.area) / poly.area,
        "min scaled jacobian": float(mesh.quality()["min_scaled_jacobian"]),
        "load s": t1 - t0,
        "mesh s": t2 - t1 - (t1 - t0),
        "warnings": list(mesh.meta.get("warnings", [])),
    }


def domain_source(poly: Polygon) -> Polygon:
    return poly


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep-points", action="store_true")
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rows = []
    print(f"{'shape':22} {'points':>7} {'size':>6} {'A/h^2':>8} {'bnodes':>7} {'quads':>7} "
          f"{'ratio':>6} {'off':>8} {'dA':>8} {'minSJ':>6} {'load s':>6} "
          f"{'mesh s':>6}")  # fmt: skip
    for name, (poly, size) in shapes().items():
        if args.only and name not in args.only:
            continue
        r = run(name, poly, size, args.keep_points)
        rows.append(r)
        print(
            f"{name:22} {r['points']:7d} {size:6.3g} {r['area/size^2']:8.0f} "
            f"{r['boundary nodes']:7d} {r['quads']:7d} {r['ratio']:6.2f} {r['off outline']:8.1e} "
            f"{r['area change']:8.1e} {r['min scaled jacobian']:6.3f} {r['load s']:6.2f} "
            f"{r['mesh s']:6.1f}",
            flush=True,
        )
        for w in r["warnings"]:
            print(f"    warning: {w[:150]}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
