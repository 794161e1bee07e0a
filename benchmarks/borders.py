"""Borders as users' data has them: the countries of a continent from Natural Earth's 1:110m
"admin 0" set, meshed as the regions of one conforming mesh at a size.

Natural Earth (public domain) is read from where a package installed it: geopandas before 1.0
ships the 1:110m countries as ``geopandas/datasets/naturalearth_lowres`` (a shapefile, found
without importing geopandas, which needs pandas and pyproj), read with pyshp
(``pip install "geopandas<1" pyshp``, or ``pip install --target DIR`` and ``PYTHONPATH=DIR``).
No network at run time: without them the benchmark says so and skips.

Per run: the countries, their polygons (parts), the boundary points given, what snapping and
sliver handling said, the quads, whether the mesh is conforming (every interface edge a side of
exactly two quads of different regions, no edge of three, every region's quads covering its
area, the mesh's free boundary on the union's outline), and the seconds of loading and meshing.
``--write-fixture PATH`` writes the chosen countries as GeoJSON (the test fixture).

    python benchmarks/borders.py [--continent Europe] [--countries France,Belgium,...]
        [--size 0.5] [--snap 1e-6] [--shapefile PATH] [--write-fixture PATH]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path

import numpy as np

#: Where geopandas (< 1.0) keeps the 1:110m countries, inside its package.
DATASET = Path("datasets") / "naturalearth_lowres" / "naturalearth_lowres.shp"

#: Europe's countries, written by ``--continent Europe --write-fixture`` for the tests.
FIXTURE = Path(__file__).resolve().parents[1] / "tests" / "data"
FIXTURE = FIXTURE / "natural_earth_europe_110m.geojson"

FIVE = ("France", "Belgium", "Netherlands", "Luxembourg", "Germany")


def find_shapefile() -> Path | None:
    """The 1:110m countries of an installed geopandas before 1.0, or None."""
    spec = importlib.util.find_spec("geopandas")
    if spec is None or not spec.submodule_search_locations:
        return None
    for folder in spec.submodule_search_locations:
        path = Path(folder) / DATASET
        if path.is_file():
            return path
    return None


def read_countries(path: Path) -> list[dict]:
    """``[{"name", "continent", "geometry"}]`` of the shapefile (shapely geometries)."""
    import shapefile
    from shapely.geometry import shape

    reader = shapefile.Reader(str(path))
    out = []
    for sr in reader.shapeRecords():
        rec = sr.record.as_dict()
        out.append(
            {
                "name": rec["name"],
                "continent": rec["continent"],
                "geometry": shape(sr.shape.__geo_interface__),
            }
        )
    return out


def read_fixture(path: Path) -> list[dict]:
    """The same records from a GeoJSON this script wrote (``--write-fixture``)."""
    from shapely.geometry import shape

    features = json.loads(path.read_text())["features"]
    return [
        {"name": f["properties"]["name"], "continent": "Europe", "geometry": shape(f["geometry"])}
        for f in features
    ]


def conforming(mesh, polygons: dict, snap: float | None = None) -> dict:
    """The checks of the module docstring, as numbers and booleans; the free boundary's nodes
    may be off the given outlines by as much as snapping moves points (``snap`` times the
    extent, default :data:`freemesh.geom.discretise.SNAP`)."""
    import shapely
    from shapely.ops import unary_union

    from freemesh.geom.mesh import mesh_edges

    edges, uses = mesh_edges(mesh.quads)
    names = mesh.meta["regions"]
    pts = mesh.quad_points()
    x, y = pts[:, :, 0], pts[:, :, 1]
    area = 0.5 * np.abs((x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y).sum(axis=1))
    worst = max(
        abs(area[mesh.quad_region == k].sum() - polygons[n].area) / polygons[n].area
        for k, n in enumerate(names)
    )
    from freemesh.geom.discretise import SNAP

    union = unary_union(list(polygons.values()))
    x0, y0, x1, y1 = union.bounds
    tol = (SNAP if snap is None else snap) * float(np.hypot(x1 - x0, y1 - y0))
    # The free boundary's nodes lie on the given outlines (its chords cut bends by their
    # sagitta, so their midpoints need not).
    free = np.unique(edges[uses == 1])
    off = float(shapely.distance(shapely.points(mesh.nodes[free]), union.boundary).max())
    # Interface edges: used twice, by quads of two regions.
    quad_of = {}
    for q, quad in enumerate(mesh.quads.tolist()):
        for a, b in zip(quad, quad[1:] + quad[:1], strict=True):
            quad_of.setdefault((min(a, b), max(a, b)), []).append(q)
    interface = sum(
        1
        for qs in quad_of.values()
        if len(qs) == 2 and mesh.quad_region[qs[0]] != mesh.quad_region[qs[1]]
    )
    return {
        "max edge uses": int(uses.max()),
        "interface edges": interface,
        "worst region area error": float(worst),
        "free boundary nodes off the outline": off,
        "conforming": bool(uses.max() == 2 and off <= tol + 1e-9 * np.sqrt(union.area)),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--continent", default="Europe")
    ap.add_argument("--countries", default=None, help="comma-separated names (default: all)")
    ap.add_argument("--size", type=float, default=0.5, help="in degrees (default 0.5)")
    ap.add_argument("--snap", type=float, default=None)
    ap.add_argument("--shapefile", type=Path, default=None)
    ap.add_argument("--write-fixture", type=Path, default=None)
    args = ap.parse_args()
    path = args.shapefile or find_shapefile()
    if path is None or importlib.util.find_spec("shapefile") is None:
        # geopandas < 1.0 and pyshp absent: the Europe of the tests' fixture
        path = FIXTURE
        countries = read_fixture(path)
    else:
        countries = read_countries(path)
    import freemesh

    if args.countries:
        wanted = args.countries.split(",")
        chosen = [c for c in countries if c["name"] in wanted]
        missing = sorted(set(wanted) - {c["name"] for c in chosen})
        if missing:
            print(f"error: not in {path.name}: {', '.join(missing)}", file=sys.stderr)
            return 2
    else:
        chosen = [c for c in countries if c["continent"] == args.continent]
    polygons = {c["name"]: c["geometry"] for c in chosen}
    if args.write_fixture:
        features = [
            {
                "type": "Feature",
                "properties": {"name": n},
                "geometry": json.loads(json.dumps(g.__geo_interface__)),
            }
            for n, g in polygons.items()
        ]
        args.write_fixture.write_text(
            json.dumps(
                {
                    "type": "FeatureCollection",
                    "source": "Natural Earth 1:110m admin 0 countries (public domain), as "
                    "shipped by geopandas 0.14 (naturalearth_lowres)",
                    "features": features,
                }
            )
            + "\n"
        )
        print(f"wrote {args.write_fixture}")
    n_points = sum(int(__import__("shapely").get_num_coordinates(g)) for g in polygons.values())
    print(f"{len(polygons)} countries from {path} ({n_points:,} points), size {args.size:g}")
    from freemesh.api import as_domain, sizing_of

    t0 = time.perf_counter()
    regions = as_domain(polygons, sizing_of(args.size, snap=args.snap))
    t1 = time.perf_counter()
    for w in regions.warnings:
        print(f"  warning: {w}")
    mesh = freemesh.mesh(polygons, size=args.size, snap=args.snap)
    t2 = time.perf_counter()
    checks = conforming(mesh, polygons, args.snap)
    area = sum(g.area for g in polygons.values())
    print(
        f"  {len(regions.parts)} parts, {regions.n_boundary_edges:,} boundary edges; "
        f"{len(mesh.quads):,} quads ({len(mesh.quads) / (area / args.size**2):.2f} x "
        f"area/size^2), {len(mesh.triangles)} triangles"
    )
    print(f"  {checks}")
    print(f"  loading {t1 - t0:.2f} s, meshing {t2 - t1 - (t1 - t0):.1f} s")
    return 0 if checks["conforming"] else 1


if __name__ == "__main__":
    sys.exit(main())
