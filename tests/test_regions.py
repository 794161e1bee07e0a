"""Several regions in one conforming mesh (issue 10): parity by a spanning tree, noding,
GeoJSON features, a dict of shapely polygons, CAD faces, the output formats, bad input."""

from __future__ import annotations

import json

import meshio
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapes import occ_file

import freemesh
from freemesh.assess.metrics import mesh_quality
from freemesh.cli import main
from freemesh.geom.mesh import mesh_edges
from freemesh.geom.regions import conforming_regions, parity_increments
from freemesh.io.mesh_files import read_mesh


def test_parity_by_hand():
    # Part 0: curves 0 (outside, 3) and 1 (shared, 2): 5, odd. Part 1: curves 1 and 2 (2): 4.
    # Cheapest tree: outside -0.1- part 0 -0.05- part 1; part 1 is even, part 0 takes curve 0.
    counts = parity_increments(
        np.array([3, 2, 2]), [(0,), (0, 1), (1,)], np.array([0.1, 0.05, 0.2]), 2
    )
    assert counts.tolist() == [4, 2, 2]
    # An inclusion (part 1, only the shared curve 1: 3, odd) inside part 0 (curve 0: 5, and 1):
    # part 1 settles through curve 1 (4), which makes part 0 odd (9): curve 0 to 6.
    counts = parity_increments(np.array([5, 3]), [(0,), (0, 1)], np.array([1.0, 1.0]), 2)
    assert counts.tolist() == [6, 4]
    # Already even: unchanged.
    assert parity_increments(np.array([2, 2]), [(0,), (0, 1)], np.ones(2), 2).tolist() == [2, 2]


def test_a_t_junction_is_noded_and_an_odd_part_split():
    a = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    b = np.array([[2.0, 0.0], [3.0, 0.0], [3.0, 0.5], [2.0, 0.5]])
    rs = conforming_regions("t", [("a", [[a]]), ("b", [[b]])])
    # (2, 0.5) joins a's right edge; a then has five edges: its longest outer segment, the
    # first of the two of length 2 (bottom), is split.
    assert rs.parts[0].outer.tolist() == [[0, 0], [1, 0], [2, 0], [2, 0.5], [2, 1], [0, 1]]
    assert rs.parts[1].outer.tolist() == b.tolist()
    assert rs.warnings and "split 1 segment" in rs.warnings[0]
    with pytest.raises(freemesh.DomainError, match="odd number"):
        conforming_regions("t", [("a", [[a]]), ("b", [[b]])], odd_boundary="error")


def test_shared_points_are_bitwise_the_same():
    a = np.array([[0.0, 0.0], [1.3, 0.1], [0.9, 1.7]])
    b = np.array([[1.3, 0.1], [2.9, 1.1], [0.9, 1.7]])
    rs = conforming_regions("t", [("a", [[a]]), ("b", [[b]])], size=0.17)
    pa = {tuple(p) for p in rs.parts[0].outer.tolist()}
    pb = {tuple(p) for p in rs.parts[1].outer.tolist()}
    shared = pa & pb
    # The shared edge (1.3, 0.1)-(0.9, 1.7), length 1.649: round(9.7) = 10 segments, 11 points.
    assert len(shared) == 11
    assert all(p.n_boundary_edges % 2 == 0 for p in rs.parts)


def _check_regions(mesh, polygons: dict) -> None:
    """One valid all-quad mesh of the union: every quad inside its own region (centroid and
    corners), each region's quads tiling exactly its area, no quad across an interface, no
    node twice, the mesh's boundary on the union's boundary."""
    from shapely.geometry import Point
    from shapely.ops import unary_union

    names = mesh.meta["regions"]
    assert sorted(names) == sorted(polygons)
    assert len(mesh.triangles) == 0 and mesh_quality(mesh)["non_convex_quads"] == 0
    assert len(np.unique(mesh.nodes, axis=0)) == len(mesh.nodes)
    union = unary_union(list(polygons.values()))
    tol = 1e-9 * np.sqrt(union.area)
    pts = mesh.quad_points()
    areas = 0.5 * np.abs(
        (
            pts[:, :, 0] * np.roll(pts[:, :, 1], -1, 1)
            - np.roll(pts[:, :, 0], -1, 1) * pts[:, :, 1]
        ).sum(axis=1)
    )
    for k, name in enumerate(names):
        mine = mesh.quad_region == k
        region = polygons[name]
        assert abs(areas[mine].sum() - region.area) < 1e-9 * region.area
        grown = region.buffer(tol)
        assert all(region.contains(Point(*c)) for c in pts[mine].mean(axis=1))
        assert all(grown.covers(Point(*c)) for c in pts[mine].reshape(-1, 2))
    edges, uses = mesh_edges(mesh.quads)
    assert uses.max() == 2
    border = union.boundary
    outer = edges[uses == 1]
    mid = 0.5 * (mesh.nodes[outer[:, 0]] + mesh.nodes[outer[:, 1]])
    assert all(border.distance(Point(*m)) < 1e-7 * np.sqrt(union.area) for m in mid)


def test_two_geojson_regions_at_size_1(tmp_path, capsys):
    """The issue's done-when: two polygons sharing an edge, named by properties.name."""
    from shapely.geometry import shape

    steel = [[0, 0], [8, 0], [9, 5], [0, 5], [0, 0]]
    # The rubber's left side is only part of the steel's slanted edge (a T-junction).
    rubber = [[8, 0], [14, 0], [13, 4], [8.8, 4], [8, 0]]
    features = [
        {
            "type": "Feature",
            "properties": {"name": n},
            "geometry": {"type": "Polygon", "coordinates": [c]},
        }
        for n, c in (("steel", steel), ("rubber", rubber))
    ]
    src = tmp_path / "parts.geojson"
    src.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    for ext in ("json", "msh", "vtu", "inp"):
        assert main(["mesh", str(src), "--size", "1", "-o", str(tmp_path / f"m.{ext}")]) == 0
    mesh = read_mesh(tmp_path / "m.json")
    polygons = {f["properties"]["name"]: shape(f["geometry"]) for f in features}
    _check_regions(mesh, polygons)
    # Shared nodes along the interface (8, 0)-(8.8, 4): about 4.08 long at size 1.
    on = np.abs(5 * (mesh.nodes[:, 0] - 8) - (mesh.nodes[:, 1])) < 1e-9
    assert on.sum() >= 5
    # The .msh read back by meshio: one physical group per region, the quads' tags by region.
    m = meshio.read(tmp_path / "m.msh")
    assert {k: int(v[0]) for k, v in m.field_data.items()} == {"steel": 1, "rubber": 2}
    tags = m.cell_data_dict["gmsh:physical"]["quad"]
    assert (tags == mesh.quad_region + 1).all()
    assert (read_mesh(tmp_path / "m.msh").quad_region == mesh.quad_region).all()
    # .vtu: cell data; .inp: one element set per region.
    assert (
        meshio.read(tmp_path / "m.vtu").cell_data_dict["region"]["quad"] == mesh.quad_region
    ).all()
    inp = (tmp_path / "m.inp").read_text()
    assert "*ELSET, ELSET=steel" in inp and "*ELSET, ELSET=rubber" in inp
    # `freemesh check` summarises the region set part by part.
    capsys.readouterr()
    assert main(["check", str(src), "--size", "1"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("regions of 'parts': ok, 2 region(s)") and "region 'rubber'" in out


def test_a_dict_of_shapely_polygons_with_an_inclusion():
    from shapely.geometry import Point, Polygon

    disk = Point(30, 20).buffer(10, 16)
    plate = Polygon([(0, 0), (60, 0), (60, 40), (0, 40)]).difference(disk)
    tab = Polygon([(60, 5), (80, 5), (80, 25), (60, 25)])
    polygons = {"plate": plate, "insert": disk, "tab": tab}
    # Every given point kept, so that the quads tile each region exactly (resampled, the
    # disk's chords would cut its bends: tests/test_sizing.py, tests/test_borders.py).
    mesh = freemesh.mesh(polygons, size=2.5, keep_points=True)
    _check_regions(mesh, polygons)
    assert [p["region"] for p in mesh.meta["parts"]] == ["plate", "insert", "tab"]


def test_without_a_size_every_point_is_a_node():
    from shapely.affinity import translate
    from shapely.geometry import Polygon
    from shapes import grid_rectangle

    a = Polygon(grid_rectangle(4, 3))
    b = translate(Polygon(grid_rectangle(3, 3, 0.5)), 4.0, 0.5)  # half of a's right edge, finer
    polygons = {"a": a, "b": b}
    mesh = freemesh.mesh(polygons)
    _check_regions(mesh, polygons)
    given = {tuple(p) for g in (a, b) for p in np.asarray(g.exterior.coords)[:-1].tolist()}
    assert given <= {tuple(p) for p in mesh.nodes.tolist()}


def test_a_multipolygon_is_one_region_of_touching_parts():
    from shapely.geometry import MultiPolygon, Polygon

    a = Polygon([(0, 0), (3, 0), (3, 2), (0, 2)])
    b = Polygon([(3, 0), (5, 0), (5, 2), (3, 2)])
    far = Polygon([(7, 0), (9, 0), (8, 2)])
    mesh = freemesh.mesh(MultiPolygon([a, b, far]), size=0.5)
    assert mesh.meta["regions"] == ["polygon"] and (mesh.quad_region == 0).all()
    assert abs(mesh.area() - 6 - 4 - 2) < 1e-9
    edges, uses = mesh_edges(mesh.quads)
    assert uses.max() == 2 and (uses == 2).sum() > 0


def _three_faces(path, overlap: bool = False):
    """A STEP file of three faces: a plate with a hole, the disk filling it, a tab touching
    half of the plate's right edge (or overlapping it)."""

    def build(occ):
        plate = occ.addRectangle(0, 0, 0, 60, 40)
        disk = occ.addDisk(30, 20, 0, 10, 10)
        occ.cut([(2, plate)], [(2, disk)], removeTool=False)
        occ.addRectangle(50 if overlap else 60, 0, 0, 30, 20)

    return occ_file(path, build)


def test_step_faces_are_regions(tmp_path):
    src = _three_faces(tmp_path / "three.step")
    out = tmp_path / "three.msh"
    assert main(["mesh", str(src), "--size", "2", "-o", str(out)]) == 0
    mesh = read_mesh(out)
    assert len(mesh.triangles) == 0 and mesh_quality(mesh)["non_convex_quads"] == 0
    assert abs(mesh.area() - (60 * 40 + 30 * 20)) < 0.01 * 3000  # the disk is a polygon
    assert mesh.meta["regions"] == ["face1", "face2", "face3"]
    pts = mesh.quad_points()
    signed = 0.5 * (
        pts[:, :, 0] * np.roll(pts[:, :, 1], -1, 1) - np.roll(pts[:, :, 0], -1, 1) * pts[:, :, 1]
    ).sum(axis=1)
    region_area = np.bincount(mesh.quad_region, weights=signed)
    # The disk (r = 10) and the tab (30 x 20); the plate the rest.
    assert abs(region_area[1] - np.pi * 100) < 0.01 * np.pi * 100
    assert abs(region_area[2] - 600) < 1e-6
    edges, uses = mesh_edges(mesh.quads)
    assert uses.max() == 2
    # The disk's nodes on its circle are the plate's: every node of the circle lies on both.
    r = np.hypot(mesh.nodes[:, 0] - 30, mesh.nodes[:, 1] - 20)
    on_circle = np.abs(r - 10) < 1e-6
    in_disk = np.unique(mesh.quads[mesh.quad_region == 1])
    in_plate = np.unique(mesh.quads[mesh.quad_region == 0])
    circle = np.flatnonzero(on_circle)
    assert len(circle) >= 30 and np.isin(circle, in_disk).all() and np.isin(circle, in_plate).all()


def test_bad_regions_are_one_line_errors_and_no_file(tmp_path, capsys):
    cases = {}
    square = [[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]]
    shifted = [[2, 1], [6, 1], [6, 5], [2, 5], [2, 1]]
    bow = [[4, 0], [8, 4], [8, 0], [4, 4], [4, 0]]
    for name, second, words in (("overlap", shifted, "overlap"), ("bow", bow, "region 'b'")):
        path = tmp_path / f"{name}.geojson"
        feats = [
            {
                "type": "Feature",
                "properties": {"name": n},
                "geometry": {"type": "Polygon", "coordinates": [c]},
            }
            for n, c in (("a", square), ("b", second))
        ]
        path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
        cases[path] = words
    cases[_three_faces(tmp_path / "faces.step", overlap=True)] = "overlap"
    empty = tmp_path / "none.geojson"
    empty.write_text(json.dumps({"type": "FeatureCollection", "features": []}))
    cases[empty] = "no polygon"
    nogeom = tmp_path / "nogeom.geojson"
    nogeom.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "features": [{"type": "Feature", "properties": {}, "geometry": None}],
            }
        )
    )
    cases[nogeom] = "no geometry"
    for path, words in cases.items():
        out = tmp_path / "x.msh"
        assert main(["mesh", str(path), "--size", "1", "-o", str(out)]) == 2, path
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1 and words in err, err
        assert not out.exists()


@st.composite
def _split_polygon(draw):
    """A random domain (a blob with holes, or a polygon with uneven spacing) cut by one or two
    random lines into pieces, each a region (slivers left out)."""
    from shapely.geometry import LineString, Polygon
    from shapely.ops import split

    from freemesh.geom.generate import random_domain

    kind = draw(st.sampled_from(["holes", "uneven"]))
    d = random_domain(kind, draw(st.integers(0, 10_000)))
    poly = Polygon(d["outer"], d["holes"])
    pieces = [poly]
    scale = np.sqrt(poly.area)
    cx, cy = np.asarray(poly.centroid.coords[0])
    for _ in range(draw(st.integers(1, 2))):
        angle = draw(st.floats(0, np.pi))
        off = draw(st.floats(-0.2, 0.2)) * scale
        along = np.array([np.cos(angle), np.sin(angle)])
        c = np.array([cx, cy]) + off * np.array([-along[1], along[0]])
        line = LineString([c - 4 * scale * along, c + 4 * scale * along])
        pieces = [g for p in pieces for g in split(p, line).geoms]
    # Slivers (a cut grazing a vertex) are left out: a boundary much coarser than a needle is
    # thin takes the policy minutes to give up on before the halving fallback meshes it.
    e = 0.02 * scale
    pieces = [
        p
        for p in pieces
        if p.area > 0.01 * poly.area and p.buffer(-e).buffer(e).area > 0.97 * p.area
    ]
    assume(pieces)
    return {f"r{k}": p for k, p in enumerate(pieces)}, scale / draw(st.sampled_from([6, 10, 16]))


@settings(max_examples=8, deadline=None)
@given(_split_polygon())
def test_random_polygons_cut_into_regions_mesh_conforming(case):
    polygons, size = case
    # Every given point kept: the quads tile each region exactly (resampling cuts bends).
    mesh = freemesh.mesh(polygons, size=size, keep_points=True)
    _check_regions(mesh, polygons)


def test_halving_shares_midpoints_and_is_the_fallback(monkeypatch):
    from freemesh.errors import MeshingError
    from freemesh.extraction import regions as meshing
    from freemesh.extraction.policy import load_shipped_policy
    from freemesh.geom.regions import halved

    a = np.array([[0.0, 0.0], [1.3, 0.1], [0.9, 1.7]])
    b = np.array([[1.3, 0.1], [2.9, 1.1], [0.9, 1.7]])
    rs = conforming_regions("t", [("a", [[a]]), ("b", [[b]])], size=0.3)
    twice = halved(rs)
    for before, after in zip(rs.parts, twice.parts, strict=True):
        assert after.n_boundary_edges == 2 * before.n_boundary_edges
        assert (after.outer[::2] == before.outer).all()
    shared = {tuple(p) for p in twice.parts[0].outer.tolist()}
    shared &= {tuple(p) for p in twice.parts[1].outer.tolist()}
    assert (
        len(shared)
        == 2
        * (
            len(
                {tuple(p) for p in rs.parts[0].outer.tolist()}
                & {tuple(p) for p in rs.parts[1].outer.tolist()}
            )
            - 1
        )
        + 1
    )
    # A policy that gives up on the boundary as given: the halved one is meshed, with a warning.
    real = meshing.mesh_until_done
    first = rs.parts[0].n_boundary_edges

    def picky(domain, *args, **kwargs):
        if domain.n_boundary_edges == first:
            raise MeshingError("gave up (test)")
        return real(domain, *args, **kwargs)

    monkeypatch.setattr(meshing, "mesh_until_done", picky)
    mesh = meshing.mesh_geometry(rs, load_shipped_policy())
    assert mesh.meta["boundary_halved"] == 1
    assert any("split into 2" in w for w in mesh.meta["warnings"])
    assert len(mesh.meta["parts"]) == 2 and mesh_edges(mesh.quads)[1].max() == 2

    def never(domain, *args, **kwargs):
        raise MeshingError("gave up (test)")

    monkeypatch.setattr(meshing, "mesh_until_done", never)
    with pytest.raises(MeshingError, match="halved, 2 times"):
        meshing.mesh_geometry(rs, load_shipped_policy())


def test_a_face_in_a_tilted_plane_is_meshed_in_its_own_axes(tmp_path, capsys):
    def tilted(occ):
        plate = occ.addRectangle(0, 0, 0, 40, 20)
        hole = occ.addDisk(12, 10, 0, 4, 4)
        occ.cut([(2, plate)], [(2, hole)])
        occ.rotate(occ.getEntities(2), 0, 0, 0, 1, 1, 0, 0.7)
        occ.translate(occ.getEntities(2), 3, -2, 5)

    src = occ_file(tmp_path / "tilted.step", tilted)
    out = tmp_path / "t.json"
    assert main(["mesh", str(src), "--size", "2", "-o", str(out)]) == 0
    assert "plane's own axes" in capsys.readouterr().err
    mesh = read_mesh(out)
    assert abs(mesh.area() - (800 - np.pi * 16)) < 0.01 * 800
    assert mesh_quality(mesh)["non_convex_quads"] == 0 and len(mesh.triangles) == 0
    assert any("plane's own axes" in w for w in mesh.meta["warnings"])


def test_non_planar_and_non_coplanar_faces_are_refused(tmp_path, capsys):
    def cylinder(occ):
        occ.addCylinder(0, 0, 0, 0, 0, 10, 3)

    def folded(occ):
        occ.addRectangle(0, 0, 0, 10, 10)
        occ.addRectangle(20, 0, 0, 10, 10)
        occ.rotate([(2, 2)], 20, 0, 0, 0, 1, 0, 0.5)

    for build, words in ((cylinder, "not planar"), (folded, "not in one plane")):
        src = occ_file(tmp_path / f"{build.__name__}.step", build)
        out = tmp_path / "x.json"
        assert main(["mesh", str(src), "--size", "1", "-o", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and err.count("\n") == 1 and words in err, err
        assert not out.exists()
