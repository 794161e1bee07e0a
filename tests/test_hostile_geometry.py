"""Hostile geometry files through the library (``load_geometry``, ``load_cad``): none may run
code, hang, exhaust memory or fail with anything but one DomainError line (the "hostile input"
issue). Gmsh scripts refused unless trusted, and then stopped by their limits; STEP files read
by a Gmsh child whose printing is captured, their faces counted first; the element estimate
before any discretisation for every input kind; damaged DXF entities named by type and handle;
and no Python warning on the way (every test here turns warnings into errors)."""

from __future__ import annotations

import json
import math
import os
import random
import time
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from shapes import occ_file

import freemesh.io.cad as cad
import freemesh.io.dxf as dxf
import freemesh.io.geometry_files as gf
from freemesh.cli import main
from freemesh.errors import DomainError
from freemesh.geom.discretise import (
    MAX_BOUNDARY_SEGMENTS,
    Sizing,
    check_estimate,
    estimated_elements,
    estimated_segments,
)
from freemesh.geom.regions import RegionSet
from freemesh.io.cad import load_cad
from freemesh.io.geometry_files import checked_sizing, load_geometry

pytestmark = pytest.mark.filterwarnings("error")

SQUARE_GEO = (
    "Point(1) = {0, 0, 0}; Point(2) = {4, 0, 0}; Point(3) = {4, 3, 0}; Point(4) = {0, 3, 0};\n"
    "Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};\n"
    "Curve Loop(1) = {1, 2, 3, 4}; Plane Surface(1) = {1};\n"
)


def refused(call, *words: str) -> str:
    """The one-line DomainError message of ``call()``, which must hold ``words``."""
    with pytest.raises(DomainError) as info:
        call()
    message = str(info.value)
    assert message and "\n" not in message and "\r" not in message, message
    for w in words:
        assert w in message, (w, message)
    return message


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


# ---------------------------------------------------------------------------------------------
# A. Gmsh scripts


SCRIPTS = {
    "systemcall": 'SystemCall "touch pwned";\n' + SQUARE_GEO,
    "printf": 'Printf("leak") > "leak.txt";\n' + SQUARE_GEO,
    "save": SQUARE_GEO + 'Save "leak.msh";\n',
    "sleep": "Sleep 1000;\n" + SQUARE_GEO,
    "loop": "For i In {1:1e12}\nEndFor\n" + SQUARE_GEO,
    "exit": SQUARE_GEO + "Exit;\n",
}


@pytest.mark.parametrize("kind", sorted(SCRIPTS))
def test_a_script_is_refused_without_trust_and_runs_nothing(tmp_path, monkeypatch, kind):
    monkeypatch.chdir(tmp_path)
    script = write(tmp_path / "part" / "s.geo", SCRIPTS[kind])
    t0 = time.monotonic()
    for call in (
        lambda: load_geometry(script, 0.5),
        lambda: load_geometry(script),  # the script, not the missing size, is the problem
        lambda: load_cad(script, 0.5),
    ):
        refused(call, "Gmsh script", "can run commands", "--trust-script", "trust_script=True")
    assert time.monotonic() - t0 < 5
    made = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file())
    assert made == ["part/s.geo"]


def test_a_trusted_script_runs_in_a_child_in_a_fresh_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    script = write(tmp_path / "part" / "s.geo", SCRIPTS["systemcall"])
    domain = load_geometry(script, 0.5, trust_script=True)
    assert abs(domain.area - 12.0) < 1e-9 and domain.n_boundary_edges == 28
    # SystemCall ran in the child's temporary folder, which is gone.
    assert not (tmp_path / "pwned").exists() and not (tmp_path / "part" / "pwned").exists()
    assert not list(Path(os.environ.get("TMPDIR", "/tmp")).glob("freemesh-gmsh-*/pwned"))


def test_a_trusted_script_gets_a_real_area_and_the_bound(tmp_path):
    # Gmsh's own kernel (no OCC mass): a 10 x 10 square with a 2 x 2 hole, area 96.
    holed = write(
        tmp_path / "h.geo",
        "Point(1)={0,0,0}; Point(2)={10,0,0}; Point(3)={10,10,0}; Point(4)={0,10,0};\n"
        "Line(1)={1,2}; Line(2)={2,3}; Line(3)={3,4}; Line(4)={4,1};\n"
        "Point(5)={4,4,0}; Point(6)={6,4,0}; Point(7)={6,6,0}; Point(8)={4,6,0};\n"
        "Line(5)={5,6}; Line(6)={6,7}; Line(7)={7,8}; Line(8)={8,5};\n"
        "Curve Loop(1)={1,2,3,4}; Curve Loop(2)={5,6,7,8}; Plane Surface(1)={1,2};\n",
    )
    assert abs(load_cad(holed, 0.5, trust_script=True).area - 96.0) < 1e-9
    refused(lambda: load_cad(holed, 1e-3, trust_script=True), "more than 1,000,000", "area 96")
    big = write(
        tmp_path / "big.geo",
        SQUARE_GEO.replace("{4, 0, 0}", "{1e4, 0, 0}")
        .replace("{4, 3, 0}", "{1e4, 1e4, 0}")
        .replace("{0, 3, 0}", "{0, 1e4, 0}"),
    )
    t0 = time.monotonic()
    refused(lambda: load_cad(big, 1e-3, trust_script=True), "about 1e+14 elements")
    assert time.monotonic() - t0 < 10


@pytest.mark.parametrize("kind", ["sleep", "loop"])
def test_a_trusted_script_that_hangs_is_stopped_by_the_time_limit(tmp_path, kind):
    script = write(tmp_path / "s.geo", SCRIPTS[kind])
    t0 = time.monotonic()
    refused(
        lambda: load_cad(script, 0.5, trust_script=True, time_limit=2.0),
        "took more than 2 s",
        "time limit",
    )
    assert time.monotonic() - t0 < 10


def test_the_time_limit_applies_through_load_geometry(tmp_path, monkeypatch):
    monkeypatch.setattr(cad, "CAD_TIME_LIMIT", 1.5)
    script = write(tmp_path / "s.geo", SCRIPTS["sleep"])
    refused(lambda: load_geometry(script, 0.5, trust_script=True), "took more than 1.5 s")


def test_a_trusted_script_that_exits_or_hogs_memory_is_reported(tmp_path):
    exits = write(tmp_path / "e.geo", SCRIPTS["exit"])
    refused(lambda: load_cad(exits, 0.5, trust_script=True), "ended Gmsh's process", "Exit;")
    hog = write(tmp_path / "m.geo", "a() = {1:3e8};\n" + SQUARE_GEO)  # 2.4 GB of numbers
    refused(
        lambda: load_cad(hog, 0.5, trust_script=True, time_limit=20, memory_limit=600 * 2**20),
        "memory limit",
    )


@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs Linux's /proc")
def test_what_a_trusted_script_starts_is_stopped_with_it(tmp_path):
    marker = f"{random.randrange(10**6, 10**7)}.5"
    script = write(tmp_path / "s.geo", f'SystemCall "sleep {marker} &";\n' + SQUARE_GEO)
    load_cad(script, 0.5, trust_script=True)
    time.sleep(0.2)
    alive = []
    for proc in Path("/proc").iterdir():
        with_marker = False
        try:
            with_marker = marker in (proc / "cmdline").read_bytes().decode(errors="replace")
        except OSError:
            pass
        if with_marker:
            alive.append(proc.name)
    assert not alive


# ---------------------------------------------------------------------------------------------
# B. STEP through OCC


def test_gmsh_printing_never_reaches_the_terminal(tmp_path, capfd):
    garbage = write(tmp_path / "g.step", "ISO-10303-21;\nthis is not a step file\n")
    capfd.readouterr()
    message = refused(lambda: load_geometry(garbage, 1.0), "cannot read CAD file")
    assert "(Gmsh: StepFile" in message and "Incorrect syntax" in message
    assert "\x1b" not in message  # OCC's colours stripped
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    refused(lambda: load_geometry(tmp_path / "missing.step", 1.0), "no such file")
    assert capfd.readouterr() == ("", "")


def test_a_part_of_too_many_faces_is_refused_after_a_quick_import(tmp_path, monkeypatch):
    def grid(occ):
        for i in range(2):
            for j in range(2):
                occ.addRectangle(i, j, 0, 1, 1)

    step = occ_file(tmp_path / "g.step", grid)
    assert len(load_geometry(step, 0.25).parts) == 4
    monkeypatch.setattr(cad, "MAX_CAD_FACES", 3)
    refused(lambda: load_geometry(step, 0.25), "has 4 faces; at most 3 are read")
    monkeypatch.setattr(cad, "MAX_CAD_FACES", 300)
    monkeypatch.setattr(cad, "MAX_CAD_CURVES", 10)
    refused(lambda: load_geometry(step, 0.25), "curves; at most 10 are read")


def test_a_thin_step_strip_is_refused_by_its_boundary(tmp_path):
    strip = occ_file(tmp_path / "s.step", lambda occ: occ.addRectangle(0, 0, 0, 1e6, 1e-6))
    t0 = time.monotonic()
    # Area 1: 10^4 elements by area alone; its 2e8 boundary segments are what is refused.
    refused(lambda: load_geometry(strip, 0.01), "about 2e+08 elements", "more than 1,000,000")
    assert time.monotonic() - t0 < 10


def test_cad_limits_on_bytes_and_time(tmp_path, monkeypatch):
    step = occ_file(tmp_path / "r.step", lambda occ: occ.addRectangle(0, 0, 0, 4, 3))
    refused(lambda: load_cad(step, 0.5, time_limit=0.01), "time limit for reading a CAD file")
    monkeypatch.setattr(cad, "MAX_CAD_BYTES", 100)
    refused(lambda: load_geometry(step, 0.5), "bytes; at most 100 are read")


# ---------------------------------------------------------------------------------------------
# C. Bounds before work, and sizes


def test_the_estimate_by_hand():
    s = Sizing(1.0)
    # A 10 x 10 square: 100 by area, 40 boundary segments.
    assert estimated_elements(100.0, [10.0] * 4, s) == 140.0
    # A circle of radius 7 at size 4: 12 segments (2 pi 7 / 12 each); a strip 1000 x 0.001 at
    # size 1: 1 by area, 2000 by its boundary, whose short sides still get one segment each.
    assert estimated_segments([2 * math.pi * 7], Sizing(4.0), [1 / 7]) == pytest.approx(12.0)
    assert estimated_elements(1.0, [1000.0, 1e-3, 1000.0, 1e-3], s) == pytest.approx(2003.0)
    # --size-max below --size sets the straight size; sizes that overflow give inf, not errors.
    assert estimated_elements(1.0, [4.0], Sizing(5.0, size_max=1e-5)) > 1e10
    assert estimated_elements(1.0, [4.0], Sizing(1e-300)) == math.inf
    with pytest.raises(DomainError, match="more than 1e\\+308 elements"):
        check_estimate("'x'", 1.0, np.array([4.0]), Sizing(1e-300))
    with pytest.raises(DomainError, match="no finite area"):
        check_estimate("'x'", math.inf, np.array([4.0]), s)
    # Few elements but too many boundary segments: a strip 3e5 x 0.001.
    n = MAX_BOUNDARY_SEGMENTS
    with pytest.raises(DomainError, match="boundary segments"):
        check_estimate("'x'", n * 1e-3, np.array([0.6 * n, 1e-3, 0.6 * n, 1e-3]), s)


SQUARE = [[0, 0], [4, 0], [4, 3], [0, 3]]


def test_every_input_kind_is_bounded_before_discretising(tmp_path, monkeypatch):
    def never(*args, **kwargs):
        raise AssertionError("discretised before the estimate")

    monkeypatch.setattr(gf, "discretise_polygon", never)
    monkeypatch.setattr(gf, "conforming_regions", never)
    monkeypatch.setattr(dxf, "_discretise", never)
    square = write(tmp_path / "d.json", json.dumps(SQUARE))
    strip = write(tmp_path / "s.json", json.dumps([[0, 0], [1e6, 0], [1e6, 100], [0, 100]]))
    wkt = write(tmp_path / "p.wkt", "POLYGON ((0 0, 4 0, 4 3, 0 3, 0 0))")
    regions = write(
        tmp_path / "r.geojson",
        json.dumps(
            {
                "type": "MultiPolygon",
                "coordinates": [[[[0, 0], [2, 0], [2, 3], [0, 3]]], [[[2, 0], [4, 0], [4, 3]]]],
            }
        ),
    )
    circle = tmp_path / "c.dxf"
    doc = _dxf()
    doc.modelspace().add_circle((0, 0), 1e6)
    doc.saveas(circle)
    cases = [
        (square, 1e-300, "more than 1e+308 elements on domain 'd'"),
        (square, Sizing(5.0, size_max=1e-5), "--size 5 --size-max 1e-05 asks for about 1.2e+11"),
        (strip, 0.5, "about 4.04e+08 elements on domain 's' (area 1e+08"),
        (wkt, 1e-4, "about 1.2e+09 elements"),
        (regions, 1e-4, "on regions of 'r'"),
        (circle, 0.01, "about 3.14e+16 elements on"),
        (circle, Sizing(5.0, size_max=1e-5), "--size-max 1e-05"),
    ]
    for path, size, words in cases:
        t0 = time.monotonic()
        refused(lambda p=path, s=size: load_geometry(p, s), words, "is refused")
        assert time.monotonic() - t0 < 5, path


def test_sizes_of_any_real_type_are_accepted_and_others_refused(tmp_path):
    square = write(tmp_path / "d.json", json.dumps(SQUARE))
    for size in (np.float32(1), np.float64(1), np.float16(1), np.int64(1), np.uint8(1), 1,
                 Fraction(1, 1), 1.0):  # fmt: skip
        assert checked_sizing(size) == Sizing(1.0)
        assert type(checked_sizing(size).size) is float
        assert load_geometry(square, size).n_boundary_edges == 14
    assert checked_sizing(Sizing(np.float32(2), np.int32(1), np.float64(2))) == Sizing(
        2.0, 1.0, 2.0
    )
    for size in (True, np.bool_(True), 1j, complex(1, 0), math.nan, np.float32("nan"), math.inf,
                 -1, 0, -0.0, np.float64(-2), "1", [1], 10**400, 10**5000,
                 Fraction(-1, 2)):  # fmt: skip
        refused(lambda s=size: load_geometry(square, s), "--size must be a positive number")
    refused(lambda: checked_sizing(Sizing(1.0, size_min=math.nan)), "--size-min must be")
    refused(lambda: checked_sizing(Sizing(1.0, size_max=np.float32(-1))), "--size-max must be")


def test_a_number_of_5000_digits_is_a_domain_error(tmp_path):
    digits = "1" + "0" * 5000
    points = write(tmp_path / "d.json", f"[[0, 0], [{digits}, 0], [1, 1], [0, 1]]")
    refused(lambda: load_geometry(points), "digits")
    geojson = write(
        tmp_path / "g.geojson",
        '{"type": "Polygon", "coordinates": [[[0, 0], [' + digits + ", 0], [1, 1], [0, 0]]]}",
    )
    refused(lambda: load_geometry(geojson, 1.0), "digits")
    wkt = write(tmp_path / "w.wkt", f"POLYGON ((0 0, {digits} 0, 1 1, 0 0))")
    refused(lambda: load_geometry(wkt, 1.0))


# ---------------------------------------------------------------------------------------------
# D. DXF


def _dxf():
    import ezdxf

    return ezdxf.new()


def _one_entity(path: Path, add) -> str:
    """A drawing of one entity made by ``add(modelspace)`` (and a valid square around it, so
    the drawing has a contour); the entity's name as the errors give it."""
    doc = _dxf()
    msp = doc.modelspace()
    msp.add_lwpolyline([(-50, -50), (50, -50), (50, 50), (-50, 50)], close=True)
    e = add(msp)
    doc.saveas(path)
    return f"{e.dxftype()} #{e.dxf.handle}"


def _bulged(b):
    return lambda msp: msp.add_lwpolyline(
        [(0, 0, 0, 0, 0), (10, 0, 0, 0, b), (10, 10, 0, 0, 0), (0, 10, 0, 0, 0)],
        format="xyseb",
        close=True,
    )


def _polyline_2d(msp):
    return msp.add_polyline2d([(0, 0), (4, 0), (4, math.nan), (0, 4)], close=True)


DXF_CASES = {
    "bulge-1e300": (_bulged(1e300), "vertex 1 has a bulge of 1e+300: an arc of a full turn"),
    "bulge-nan": (_bulged(math.nan), "vertex 1 has a non-finite bulge (nan)"),
    "bulge-inf": (_bulged(math.inf), "vertex 1 has a non-finite bulge (inf)"),
    "vertex-nan": (
        lambda msp: msp.add_lwpolyline([(0, 0), (10, 0), (10, math.nan), (0, 10)], close=True),
        "vertex 2 has a non-finite coordinate: (10, nan)",
    ),
    "polyline-vertex-nan": (_polyline_2d, "vertex 2 has a non-finite coordinate"),
    "vertex-huge": (
        lambda msp: msp.add_lwpolyline([(0, 0), (1e200, 0), (0, 10)], close=True),
        "vertex 1 has too large a coordinate",
    ),
    "line-inf": (lambda msp: msp.add_line((0, 0), (math.inf, 1)), "the end has a non-finite"),
    "circle-radius-0": (lambda msp: msp.add_circle((0, 0), 0.0), "has radius 0; it must be"),
    "circle-radius-negative": (lambda msp: msp.add_circle((0, 0), -5.0), "has radius -5"),
    "circle-radius-nan": (lambda msp: msp.add_circle((0, 0), math.nan), "has radius nan"),
    "circle-centre-nan": (
        lambda msp: msp.add_circle((math.nan, 0), 5.0),
        "the centre has a non-finite coordinate",
    ),
    "arc-angle-nan": (
        lambda msp: msp.add_arc((0, 0), 5.0, math.nan, 90.0),
        "non-finite start or end angle",
    ),
    "spline-four-coincident-fit-points": (
        lambda msp: msp.add_spline([(1, 1)] * 4),
        "cannot be drawn as a curve (IndexError",
    ),
    "spline-fit-point-nan": (
        lambda msp: msp.add_spline([(0, 0), (1, math.nan), (2, 0), (3, 1)]),
        "fit point 1 has a non-finite coordinate",
    ),
    "polyline-of-one-point": (
        lambda msp: msp.add_lwpolyline([(3, 3), (3, 3), (3, 3)], close=True),
        "makes a contour of no length",
    ),
}


@pytest.mark.parametrize("case", sorted(DXF_CASES))
def test_a_damaged_dxf_entity_is_named(tmp_path, case):
    add, words = DXF_CASES[case]
    path = tmp_path / "p.dxf"
    name = _one_entity(path, add)
    message = refused(lambda: load_geometry(path, 1.0), words)
    assert message.startswith("DXF file '") and f"': {name} " in message, message


def test_dxf_limits_on_bytes_and_entities(tmp_path, monkeypatch):
    doc = _dxf()
    for k in range(11):
        doc.modelspace().add_line((k, 0), (k + 1, 0))
    path = tmp_path / "l.dxf"
    doc.saveas(path)
    monkeypatch.setattr(dxf, "MAX_DXF_ENTITIES", 10)
    refused(lambda: load_geometry(path, 1.0), "has 11 entities; at most 10 are read")
    monkeypatch.setattr(dxf, "MAX_DXF_BYTES", 1000)
    refused(lambda: load_geometry(path, 1.0), "bytes; at most 1,000 are read")
    doc = _dxf()
    doc.modelspace().add_spline([(k, (-1) ** k) for k in range(12)])
    doc.saveas(path)
    monkeypatch.setattr(dxf, "MAX_DXF_BYTES", 2**20)
    monkeypatch.setattr(dxf, "MAX_SPLINE_POINTS", 10)
    refused(lambda: load_geometry(path, 1.0), "splines of", "points in all; at most 10")


def _chains_by_pairs(pieces, tol):
    """The former quadratic chaining, the reference for the dictionary of end points."""
    left, out = list(pieces), []
    while left:
        chain = [left.pop(0)]
        while math.hypot(chain[-1][2] - chain[0][0], chain[-1][3] - chain[0][1]) > tol:
            x, y = chain[-1][2], chain[-1][3]
            for k, pc in enumerate(left):
                if math.hypot(pc[0] - x, pc[1] - y) <= tol:
                    chain.append(left.pop(k))
                    break
                if math.hypot(pc[2] - x, pc[3] - y) <= tol:
                    chain.append(dxf._reversed(left.pop(k)))
                    break
            else:
                return None
        out.append(chain)
    return out


def _segment(a, b):
    return (a[0], a[1], b[0], b[1], 0.0, 0.0, 0.0, 0.0, 0.0, None)


def test_chains_match_the_pairwise_search():
    rng = random.Random(3)
    jitter = [0.0, 0.0, 0.0, 0.9e-9, -0.9e-9, 1.1e-9, 2.5e-9]  # tolerance 3e-9 at extent 3
    for _ in range(1500):
        pieces = [
            _segment(
                (rng.randint(0, 3) + rng.choice(jitter), rng.randint(0, 3) + rng.choice(jitter)),
                (rng.randint(0, 3) + rng.choice(jitter), rng.randint(0, 3)),
            )
            for _ in range(rng.randint(1, 10))
        ]
        ends = np.array([pc[:4] for pc in pieces]).reshape(-1, 2)
        tol = 1e-9 * max(float(np.ptp(ends, axis=0).max()), 1.0)
        expected = _chains_by_pairs(pieces, tol)
        try:
            got = [c for c, _ in dxf._chains(pieces, list(range(len(pieces))), "x")]
        except DomainError:
            got = None
        strip = lambda cs: None if cs is None else [[pc[:4] for pc in c] for c in cs]  # noqa: E731
        assert strip(got) == strip(expected), pieces


def test_a_chain_of_100k_lines_is_joined_in_about_linear_time():
    n = 100_000 - 3
    segs = [((float(i), 0.0), (float(i + 1), 0.0)) for i in range(n)]
    segs += [((n, 0.0), (n, 5.0)), ((n, 5.0), (0.0, 5.0)), ((0.0, 5.0), (0.0, 0.0))]
    random.Random(0).shuffle(segs)
    pieces = [_segment(a, b) if k % 2 else _segment(b, a) for k, (a, b) in enumerate(segs)]
    t0 = time.monotonic()
    ((chain, first),) = dxf._chains(pieces, list(range(len(pieces))), "x")
    assert time.monotonic() - t0 < 15  # the pairwise search took minutes
    assert first == 0 and len(chain) == len(pieces)
    assert all(a[2:4] == b[:2] for a, b in zip(chain, chain[1:] + chain[:1], strict=True))


# ---------------------------------------------------------------------------------------------
# E. Warnings before an error


def test_a_refused_input_prints_no_warning(tmp_path, capsys):
    # Duplicate points make a warning; the tiny size then refuses the domain: one error line.
    dup = write(tmp_path / "d.json", json.dumps([[0, 0], [0, 0], [4, 0], [4, 3], [0, 3]]))
    assert main(["check", str(dup), "--size", "1e-5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    doc = _dxf()
    msp = doc.modelspace()
    msp.add_lwpolyline([(0, 0), (0, 0), (10, 0), (10, 10), (0, 10)], close=True)
    msp.add_circle((5, 5), 0.0)
    doc.saveas(tmp_path / "c.dxf")
    assert main(["check", str(tmp_path / "c.dxf"), "--size", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1, err


def test_the_readers_neither_print_nor_warn():
    src = Path(cad.__file__).resolve().parents[1]
    for name in ("io/cad.py", "io/cad_model.py", "io/dxf.py", "io/geometry_files.py",
                 "geom/discretise.py"):  # fmt: skip
        text = (src / name).read_text()
        assert "print(" not in text and "import warnings" not in text, name


def test_a_two_face_step_is_still_regions(tmp_path):
    def two(occ):
        occ.addRectangle(0, 0, 0, 2, 1)
        occ.addRectangle(2, 0, 0, 1, 1)

    rs = load_geometry(occ_file(tmp_path / "t.step", two), 0.25)
    assert isinstance(rs, RegionSet) and len(rs.parts) == 2 and abs(rs.area - 3.0) < 1e-9
