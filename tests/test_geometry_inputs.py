"""Geometry inputs at a target size (issue 10, first part): segment counts, polygons, a STEP
plate through Gmsh's OCC kernel, GeoJSON and WKT, the Python API, and their bad inputs."""

from __future__ import annotations

import json
import math

import meshio
import numpy as np
import pytest

import freemesh
from freemesh.assess.metrics import mesh_quality
from freemesh.cli import main
from freemesh.geom.discretise import discretise_polygon, segment_counts
from freemesh.geom.mesh import boundary_node_mask
from freemesh.io.mesh_files import read_mesh

H = 4.0


def test_segment_counts_by_hand():
    # round(10/4) = 2 (half to even), 2, round(5/4) = 1: five, odd. One more on a 10 makes its
    # segments 3.33 (|log(3.33/4)| = 0.18), on the 5 they would be 2.5 (0.47): the first 10.
    assert segment_counts(np.array([10.0, 10.0, 5.0]), 4.0).tolist() == [3, 2, 1]
    assert segment_counts(np.array([0.1, 12.0]), 4.0).tolist() == [1, 3]
    assert segment_counts(np.array([1.0]), 4.0, np.array([3])).tolist() == [4]


def test_a_polygon_at_a_size_keeps_its_corners_and_an_even_count():
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    (ring,) = discretise_polygon([square], 3.0)
    assert len(ring) == 12 and np.allclose(ring[::3], square)
    seg = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1)
    assert np.allclose(seg, 10 / 3)
    tri = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 5.0]])
    assert len(discretise_polygon([tri], 4.0)[0]) % 2 == 0
    with pytest.raises(ValueError):
        discretise_polygon([square], 0.0)


def _plate(path, with_holes: bool = True):
    """The issue's plate: 100 x 60, corners rounded r = 8, holes r = 10 at (30, 30) and r = 7
    at (72, 30), written by Gmsh's OCC kernel."""
    import gmsh

    from freemesh.io.gmsh_lock import GMSH_LOCK

    with GMSH_LOCK:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            occ = gmsh.model.occ
            plate = occ.addRectangle(0, 0, 0, 100, 60, roundedRadius=8)
            if with_holes:
                holes = [(2, occ.addDisk(30, 30, 0, 10, 10)), (2, occ.addDisk(72, 30, 0, 7, 7))]
                occ.cut([(2, plate)], holes)
            occ.synchronize()
            gmsh.write(str(path))
        finally:
            gmsh.finalize()
    return path


def _boundary_edge_lengths(mesh) -> np.ndarray:
    """Lengths of the edges that only one quad uses."""
    edges = np.sort(np.c_[mesh.quads.ravel(), np.roll(mesh.quads, -1, axis=1).ravel()], axis=1)
    uniq, count = np.unique(edges, axis=0, return_counts=True)
    outer = uniq[count == 1]
    return np.linalg.norm(mesh.nodes[outer[:, 0]] - mesh.nodes[outer[:, 1]], axis=1)


def _distance_to_plate(p: np.ndarray) -> np.ndarray:
    """Distance of points to the plate's exact boundary curves (rounded rectangle, two
    circles)."""
    x, y = p[:, 0], p[:, 1]
    # The rounded rectangle: distance to the inner rectangle [8, 92] x [8, 52], minus 8.
    dx = np.maximum(np.maximum(8 - x, x - 92), 0)
    dy = np.maximum(np.maximum(8 - y, y - 52), 0)
    outside = np.hypot(dx, dy)
    inside = np.minimum.reduce([x - 8, 92 - x, y - 8, 52 - y])
    rect = np.where((dx > 0) | (dy > 0), np.abs(outside - 8), np.abs(np.minimum(inside, 0) - 8))
    rect = np.where((dx == 0) & (dy == 0), np.minimum.reduce([x, 100 - x, y, 60 - y]), rect)
    c1 = np.abs(np.hypot(x - 30, y - 30) - 10)
    c2 = np.abs(np.hypot(x - 72, y - 30) - 7)
    return np.minimum.reduce([rect, c1, c2])


def test_the_step_plate_at_size_4(tmp_path, capsys):
    step = _plate(tmp_path / "plate.step")
    out = tmp_path / "m.json"
    assert main(["mesh", str(step), "--size", str(H), "-o", str(out)]) == 0
    mesh = read_mesh(out)
    q = mesh_quality(mesh)
    assert q["triangles"] == 0 and q["non_convex_quads"] == 0 and q["min_scaled_jacobian"] > 0
    boundary = mesh.nodes[boundary_node_mask(len(mesh.nodes), mesh.quads, mesh.triangles)]
    assert _distance_to_plate(boundary).max() < 1e-6 * H
    exact = 100 * 60 - (4 - math.pi) * 8**2 - math.pi * (10**2 + 7**2)
    assert abs(mesh.area() - exact) < 0.01 * exact
    assert 0.6 * exact / H**2 <= q["quads"] <= 1.6 * exact / H**2
    assert abs(_boundary_edge_lengths(mesh).mean() - H) < 0.25 * H


def test_bad_cad_inputs_are_one_line_errors_and_no_file(tmp_path, capsys):
    step = _plate(tmp_path / "plate.step")
    empty = tmp_path / "empty.step"
    empty.write_text("")
    garbage = tmp_path / "garbage.step"
    garbage.write_text("ISO-10303-21;\nthis is not a step file\n")
    out = tmp_path / "m.json"
    cases = [
        ([str(step)], "give the element size"),
        ([str(step), "--size", "-1"], "positive"),
        ([str(step), "--size", "0"], "positive"),
        ([str(step), "--size", "nan"], "positive"),
        ([str(step), "--size", "0.001"], "more than 1,000,000"),
        ([str(empty), "--size", "4"], "cannot read"),
        ([str(garbage), "--size", "4"], "cannot read"),
        ([str(tmp_path / "missing.step"), "--size", "4"], "no such file"),
    ]
    for argv, words in cases:
        code = main(["mesh", *argv, "-o", str(out)])
        err = capsys.readouterr().err
        assert code == 2, argv
        assert len(err.strip().splitlines()) == 1 and err.startswith("error: "), err
        assert words in err, (argv, err)
        assert not out.exists()


def test_geojson_and_wkt_polygons(tmp_path, capsys):
    square = [[0, 0], [6, 0], [6, 4], [0, 4], [0, 0]]
    hole = [[2, 1], [2, 3], [4, 3], [4, 1], [2, 1]]
    feature = {
        "type": "Feature",
        "properties": {"name": "plate"},
        "geometry": {"type": "Polygon", "coordinates": [square, hole]},
    }
    gj = tmp_path / "p.geojson"
    gj.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}))
    wkt = tmp_path / "p.wkt"
    wkt.write_text("POLYGON ((0 0, 6 0, 6 4, 0 4, 0 0), (2 1, 2 3, 4 3, 4 1, 2 1))")
    for path in (gj, wkt):
        out = tmp_path / f"{path.stem}{path.suffix}.json"
        assert main(["mesh", str(path), "--size", "0.5", "-o", str(out)]) == 0
        mesh = read_mesh(out)
        assert len(mesh.triangles) == 0 and abs(mesh.area() - 20.0) < 1e-9
        assert mesh_quality(mesh)["non_convex_quads"] == 0
    assert json.loads((tmp_path / "p.geojson.json").read_text())["meta"]["domain"] == "plate"
    # Not polygonal, and two polygons that overlap: refused in one line, no file.
    line = tmp_path / "line.geojson"
    line.write_text(json.dumps({"type": "LineString", "coordinates": [[0, 0], [1, 1]]}))
    two = tmp_path / "two.geojson"
    two.write_text(
        json.dumps({"type": "MultiPolygon", "coordinates": [[square], [[[5, 0], [8, 0], [8, 1]]]]})
    )
    for path, words in ((line, "not a polygon"), (two, "overlap")):
        out = tmp_path / "x.json"
        assert main(["mesh", str(path), "--size", "1", "-o", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and words in err and not out.exists()


def test_the_python_api_meshes_a_shapely_polygon_and_writes_msh(tmp_path):
    from shapely.geometry import Polygon

    poly = Polygon([(0, 0), (10, 0), (10, 6), (0, 6)], [[(3, 2), (3, 4), (5, 4), (5, 2)]])
    m = freemesh.mesh(poly, size=1.0)
    assert isinstance(m, freemesh.Mesh) and len(m.triangles) == 0
    assert abs(m.area() - poly.area) < 1e-9
    m.write(tmp_path / "x.msh")
    back = meshio.read(tmp_path / "x.msh")
    assert set(back.cells_dict) == {"quad"} and len(back.cells_dict["quad"]) == len(m.quads)
    assert m.quality()["quads"] == len(m.quads)
    assert m.to_meshio().cells_dict["quad"].shape == (len(m.quads), 4)
    # A list of rings, and the same file path the command line takes.
    rings = freemesh.mesh([[(0, 0), (4, 0), (4, 2), (0, 2)]], size=0.5, cleanup=False)
    assert abs(rings.area() - 8.0) < 1e-9
    with pytest.raises(freemesh.DomainError, match="positive"):
        freemesh.mesh(poly, size=-1.0)
    with pytest.raises(ValueError, match="geometry must be"):
        freemesh.mesh(42)


def _dxf_part(path):
    """An 80 x 50 plate whose right side is a bulge arc (bulge 0.5: centre (61.25, 25), radius
    31.25) with a circular hole r = 8 at (30, 25), written by ezdxf."""
    import ezdxf

    doc = ezdxf.new()
    msp = doc.modelspace()
    corners = [(0, 0, 0, 0, 0), (80, 0, 0, 0, 0.5), (80, 50, 0, 0, 0), (0, 50, 0, 0, 0)]
    msp.add_lwpolyline(corners, format="xyseb", close=True)
    msp.add_circle((30, 25), 8)
    doc.saveas(path)
    return path


def test_the_dxf_part_at_size_4(tmp_path):
    part = _dxf_part(tmp_path / "part.dxf")
    out = tmp_path / "d.json"
    assert main(["mesh", str(part), "--size", str(H), "-o", str(out)]) == 0
    mesh = read_mesh(out)
    q = mesh_quality(mesh)
    assert q["triangles"] == 0 and q["non_convex_quads"] == 0 and q["min_scaled_jacobian"] > 0
    b = mesh.nodes[boundary_node_mask(len(mesh.nodes), mesh.quads, mesh.triangles)]
    x, y = b[:, 0], b[:, 1]
    on = np.minimum.reduce(
        [
            np.where((x >= 0) & (x <= 80), np.abs(y), np.inf),
            np.where((x >= 0) & (x <= 80), np.abs(y - 50), np.inf),
            np.where((y >= 0) & (y <= 50), np.abs(x), np.inf),
            np.where(x >= 80, np.abs(np.hypot(x - 61.25, y - 25) - 31.25), np.inf),
            np.abs(np.hypot(x - 30, y - 25) - 8),
        ]
    )
    assert on.max() < 1e-6 * H
    theta = 4 * math.atan(0.5)
    exact = 80 * 50 + 31.25**2 / 2 * (theta - math.sin(theta)) - math.pi * 8**2
    assert abs(mesh.area() - exact) < 0.01 * exact
    assert 0.6 * exact / H**2 <= q["quads"] <= 1.6 * exact / H**2
    assert abs(_boundary_edge_lengths(mesh).mean() - H) < 0.25 * H


def test_bad_dxf_inputs(tmp_path, capsys):
    import ezdxf

    doc = ezdxf.new()
    doc.modelspace().add_line((0, 0), (10, 0))
    doc.modelspace().add_line((10, 0), (10, 5))
    open_dxf = tmp_path / "open.dxf"
    doc.saveas(open_dxf)
    empty = tmp_path / "empty.dxf"
    ezdxf.new().saveas(empty)
    junk = tmp_path / "junk.dxf"
    junk.write_text("not a dxf\n")
    crossing = tmp_path / "crossing.dxf"
    doc = ezdxf.new()
    doc.modelspace().add_lwpolyline([(0, 0), (10, 0), (10, 10), (0, 10)], close=True)
    doc.modelspace().add_circle((10, 5), 2)
    doc.saveas(crossing)
    out = tmp_path / "x.json"
    for path, words in (
        (open_dxf, "do not close"),
        (empty, "no closed contour"),
        (junk, "cannot read DXF"),
        (crossing, "hole"),
        (_dxf_part(tmp_path / "p.dxf"), "give the element size"),
    ):
        argv = ["mesh", str(path), "-o", str(out)] + ([] if path.stem == "p" else ["--size", "1"])
        assert main(argv) == 2, path
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and err.startswith("error: "), err
        assert words in err, (path, err)
        assert not out.exists()


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_batch_writes_one_mesh_per_input_and_reports_the_bad_one(tmp_path, capsys, jobs):
    from pathlib import Path

    domains = Path(__file__).resolve().parents[1] / "domains"
    a, b, bad = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "bad.json"
    a.write_text((domains / "pentagon.json").read_text())
    b.write_text((domains / "wedge.json").read_text())
    bad.write_text("[[0, 0], [1, 1]]")
    out = tmp_path / "out"
    argv = ["mesh", str(a), str(b), str(bad), "-o", str(out), "--format", "msh"]
    assert main([*argv, "--jobs", str(jobs)]) == 1
    captured = capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == ["a.msh", "b.msh"]
    assert set(meshio.read(out / "a.msh").cells_dict) == {"quad"}
    errors = [line for line in captured.err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "bad.json" in errors[0]
    assert captured.out.count("ok: ") == 2
    # All good: exit 0. Bad usage: exit 2, nothing written.
    assert main(["mesh", str(a), str(b), "-o", str(tmp_path / "out2")]) == 0
    assert sorted(p.name for p in (tmp_path / "out2").iterdir()) == ["a.json", "b.json"]
    capsys.readouterr()
    (tmp_path / "file.txt").write_text("")
    for extra in (["-o", str(tmp_path / "file.txt")], ["-o", str(out), "--jobs", "0"]):
        assert main(["mesh", str(a), str(b), *extra]) == 2
        assert capsys.readouterr().err.startswith("error: ")


def test_progress_bars_only_on_a_terminal(monkeypatch, capsys):
    import io

    from freemesh.io import progress as bars

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr("sys.stderr", io.StringIO())
    assert not bars.enabled() and list(bars.progress(range(3), "x")) == [0, 1, 2]
    terminal = Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    assert bars.enabled() and list(bars.progress(range(3), "counting")) == [0, 1, 2]
    assert "counting" in terminal.getvalue()
    monkeypatch.setenv("FREEMESH_PROGRESS", "0")
    assert not bars.enabled()


def test_sizing_on_curves_by_hand():
    from freemesh.geom.discretise import Sizing, curve_counts

    s = Sizing(4.0)
    # A circle of radius 7: 2 pi 7 / 12 = 3.665 < 4; radius 10: 5.24, the size wins; a line: 4;
    # curvature 10: 0.052, held at size / 8 = 0.5.
    assert np.allclose(s.local([1 / 7, 1 / 10, 0.0, 10.0]), [2 * np.pi * 7 / 12, 4, 4, 0.5])
    assert np.allclose(Sizing(4.0, size_min=1.0, size_max=3.0).local([0.0, 10.0]), [3.0, 1.0])
    # The r = 7 hole (length 43.98): 12 segments, not round(43.98 / 4) = 11.
    assert curve_counts(np.array([2 * np.pi * 7, 20.0]), np.array([1 / 7, 0.0]), s).tolist() == [
        12,
        5,
    ]


def test_size_min_and_max_on_the_command_line(tmp_path, capsys):
    import ezdxf

    doc = ezdxf.new()
    doc.modelspace().add_lwpolyline([(0, 0), (40, 0), (40, 20), (0, 20)], close=True)
    doc.modelspace().add_circle((10, 10), 2.0)
    src = tmp_path / "c.dxf"
    doc.saveas(src)

    def hole_segments(*flags):
        out = tmp_path / "m.json"
        assert main(["mesh", str(src), "--size", "4", *flags, "-o", str(out)]) == 0
        m = read_mesh(out)
        r = np.hypot(m.nodes[:, 0] - 10, m.nodes[:, 1] - 10)
        return int((np.abs(r - 2) < 1e-9).sum())

    # The hole (r = 2): 2 pi 2 / 12 = 1.05 per segment: 12; held at --size-min 2: about 6
    # (at least 8, one per 45 degrees); --size-max 2 makes the straight sides finer.
    assert hole_segments() == 12
    assert hole_segments("--size-min", "2") == 8
    assert hole_segments("--size-max", "2") == 12
    for flags, words in (
        (["--size-min", "0"], "--size-min must be a positive"),
        (["--size-max", "-1"], "--size-max must be a positive"),
    ):
        assert main(["mesh", str(src), "--size", "4", *flags, "-o", str(tmp_path / "x.json")]) == 2
        assert words in capsys.readouterr().err
    assert main(["mesh", str(src), "--size-min", "1", "-o", str(tmp_path / "x.json")]) == 2
    assert "need --size" in capsys.readouterr().err


def test_dxf_splines_closed_and_in_a_chain(tmp_path):
    import ezdxf

    doc = ezdxf.new()
    msp = doc.modelspace()
    # Outer: a line along the bottom and an open spline arching over it, end to end.
    msp.add_line((0, 0), (40, 0))
    msp.add_spline([(40, 0), (38, 12), (20, 22), (2, 12), (0, 0)])
    # A closed spline hole: an ellipse through 13 fit points, the last the first (semi-axes 6
    # and 3 at (20, 8)).
    t = np.linspace(0, 2 * np.pi, 13)
    msp.add_spline([(20 + 6 * np.cos(a), 8 + 3 * np.sin(a)) for a in t])
    src = tmp_path / "s.dxf"
    doc.saveas(src)
    out = tmp_path / "s.json"
    assert main(["mesh", str(src), "--size", "1.5", "-o", str(out)]) == 0
    mesh = read_mesh(out)
    assert len(mesh.triangles) == 0 and mesh_quality(mesh)["non_convex_quads"] == 0
    # The hole's boundary nodes lie on the ellipse (the spline through its points, within
    # 3 %: a fit-point spline strays most near its unconstrained ends); its curvature is
    # largest at the ends of the long axis, 6 / 3^2, which sets the spacing all round:
    # 2 pi 1.5 / 12 = 0.79 on its 29.06 length, about 37 segments.
    boundary = np.flatnonzero(boundary_node_mask(len(mesh.nodes), mesh.quads))
    r = np.hypot((mesh.nodes[boundary, 0] - 20) / 6, (mesh.nodes[boundary, 1] - 8) / 3)
    assert (np.abs(r[r < 1.5] - 1) < 0.03).all()
    assert 30 <= (r < 1.5).sum() <= 50  # the path's turning overestimates it a little
    # The outer contour's nodes: the line's at the size (round(40 / 1.5) = 27 segments).
    assert (np.abs(mesh.nodes[boundary, 1]) < 1e-9).sum() == 28
    assert 500 < mesh.area() < 40 * 22
