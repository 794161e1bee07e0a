"""Borders as users' data has them (issue 18 item 3): neighbours' points and edges closer than
the snapping tolerance are one, slivers thinner than it go to one side with a warning, and only
real overlaps are refused (with their area and where)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

import freemesh
from freemesh.geom.mesh import mesh_edges

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _conforming(mesh, regions: dict, area_rtol: float = 1e-5, off: float = 1e-5) -> None:
    """Every edge a side of at most two quads, the quads of each region covering its area
    (within ``area_rtol``: chords cut a curved border's bends), the free boundary's nodes on
    the union's outline (within ``off`` of its extent: snapping moves points)."""
    assert len(mesh.triangles) == 0
    edges, uses = mesh_edges(mesh.quads)
    assert uses.max() == 2
    pts = mesh.nodes[mesh.quads]
    x, y = pts[..., 0], pts[..., 1]
    area = 0.5 * (x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y).sum(axis=1)
    assert (area > 0).all()
    for k, name in enumerate(mesh.meta["regions"]):
        want = regions[name].area
        assert abs(area[mesh.quad_region == k].sum() - want) <= area_rtol * want
    union = shapely.union_all(list(regions.values()))
    free = np.unique(edges[uses == 1])
    x0, y0, x1, y1 = union.bounds
    far = shapely.distance(shapely.points(mesh.nodes[free]), union.boundary).max()
    assert far <= off * np.hypot(x1 - x0, y1 - y0)


def test_a_border_offset_by_1e_9_is_snapped_and_meshes_conformingly():
    regions = {"a": box(0, 0, 1, 1), "b": box(1 + 1e-9, 0, 2, 1)}
    mesh = freemesh.mesh(regions, size=0.25)
    assert any("snapped" in w for w in mesh.meta["warnings"])
    _conforming(mesh, regions)
    # Both regions' quads share the nodes of the border: one column of nodes at x = 1.
    border = np.abs(mesh.nodes[:, 0] - 1.0) < 1e-6
    assert border.sum() == 5


@pytest.mark.parametrize("dx", [3e-6, -3e-6])
def test_a_sliver_thinner_than_the_tolerance_goes_to_one_side(dx):
    # b's border bends 3e-6 (beyond the 2.2e-6 tolerance) away from a's (a gap) or into it
    # (an overlap): a triangle 1.5e-6 thick, given to one side.
    a = box(0, 0, 1, 1)
    b = Polygon([(1, 0), (2, 0), (2, 1), (1, 1), (1 + dx, 0.5)])
    mesh = freemesh.mesh({"a": a, "b": b}, size=0.25)
    assert any("sliver" in w for w in mesh.meta["warnings"]), mesh.meta["warnings"]
    _conforming(mesh, {"a": a, "b": b})


def test_a_real_overlap_is_refused_with_its_area_and_where():
    with pytest.raises(freemesh.InputError, match=r"overlap \(area 0\.5 .*near \(0\.[5-9]"):
        freemesh.mesh({"a": box(0, 0, 1, 1), "b": box(0.5, 0, 2, 1)}, size=0.25)


def test_without_snapping_a_tiny_offset_is_an_overlap():
    regions = {"a": box(0, 0, 1, 1), "b": box(1 - 1e-6, 0, 2, 1)}
    assert freemesh.mesh(regions, size=0.25).quad_region is not None  # snapped by default
    with pytest.raises(freemesh.InputError, match="overlap"):
        freemesh.mesh(regions, size=0.25, snap=0.0)


#: Natural Earth 1:110m admin-0 countries of Europe (public domain; written by
#: ``benchmarks/borders.py --continent Europe --write-fixture``, from geopandas 0.14's copy).
EUROPE = Path(__file__).resolve().parent / "data" / "natural_earth_europe_110m.geojson"

#: The five of the issue and their neighbours.
WEST = ("France", "Belgium", "Netherlands", "Luxembourg", "Germany", "Switzerland", "Austria",
        "Czechia", "Poland", "Denmark", "Italy", "Spain")  # fmt: skip


def _countries() -> dict:
    from shapely.geometry import shape

    features = json.loads(EUROPE.read_text())["features"]
    return {f["properties"]["name"]: shape(f["geometry"]) for f in features}


def test_natural_earth_neighbours_mesh_as_one_conforming_mesh():
    countries = _countries()
    regions = {n: countries[n] for n in WEST}
    mesh = freemesh.mesh(regions, size=0.5)
    assert sorted(mesh.meta["regions"]) == sorted(WEST)
    assert len(set(mesh.quad_region.tolist())) == len(WEST)
    assert len(mesh.triangles) == 0
    area = sum(g.area for g in regions.values())
    assert 0.6 <= len(mesh.quads) / (area / 0.5**2) <= 1.8
    sys.path.insert(0, str(BENCHMARKS))
    try:
        import borders
    finally:
        sys.path.remove(str(BENCHMARKS))
    checks = borders.conforming(mesh, regions)
    assert checks["conforming"], checks
    assert checks["interface edges"] > 0
    _conforming(mesh, regions, area_rtol=1e-2, off=1e-6 * (1 + 1e-6))


def test_the_geojson_of_a_continent_meshes_from_the_command_line(tmp_path):
    from freemesh.cli import main

    out = tmp_path / "europe.json"
    assert main(["mesh", str(EUROPE), "--size", "1", "-o", str(out)]) == 0
    mesh = json.loads(out.read_text())
    assert len(mesh["meta"]["regions"]) == len(_countries())
    assert not mesh["triangles"]
