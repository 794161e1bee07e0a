"""Hostile inputs for the command line (``tests/test_hostile.py``): generators of damaged, huge,
degenerate and malicious files, and the catalogue of cases run against CONTRACTS.md.

Every generator writes into a directory it is given and nowhere else. A :class:`Case` names the
files it makes (``make``), the command line it runs (``argv``, relative to that directory) and
what the contract says must come of it (``codes``: the allowed exit statuses; ``outputs``: the
files that must exist after a success). The assertions themselves live in the test module.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pickle
import random
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from shapes import occ_file

from freemesh.assess.metrics import QUALITY_KEYS

#: The keys that are means or minima over quads: null when the mesh has no quad.
QUAD_MEANS = (
    "element_quality",
    "min_angle_dev",
    "max_angle_dev",
    "scaled_jacobian",
    "stretch",
    "taper",
    "min_scaled_jacobian",
)

SQUARE = [[0, 0], [4, 0], [4, 4], [0, 4]]
BOWTIE = [[0, 0], [1, 1], [1, 0], [0, 1]]
DEEP = 100_000  # nesting depth of the deeply nested JSON files
ESC_NAME = "\x1b[2J\x1b[1;31mowned\x07\x9b"
#: A region name that would end the PhysicalNames section of a Gmsh file written naively.
MSH_INJECTION = 'evil"\n$EndPhysicalNames\n$Nodes\n'

Check = Callable[[Any, Path], None]


@dataclass(frozen=True)
class Case:
    """One hostile run: ``freemesh *argv`` in a fresh directory prepared by ``make``."""

    id: str
    kind: str
    make: Callable[[Path], object]
    argv: tuple[str, ...]
    codes: tuple[int, ...] = (2,)
    #: Files (relative) that must exist after exit 0 (or after a batch's exit 1); the only new
    #: files allowed.
    outputs: tuple[str, ...] = ()
    #: Words the ``error:`` line must contain (it names the problem).
    error_has: tuple[str, ...] = ()
    #: Words it must not contain (e.g. argparse's complaint about an unknown option).
    error_lacks: tuple[str, ...] = ()
    #: Extra assertions ``check(result, work_dir)`` once the generic ones pass.
    check: Check | None = None
    #: Prepared or run first: it takes seconds.
    heavy: bool = False
    #: stdout must hold no terminal control character (names from files are shown).
    printable_stdout: bool = False
    #: The directory permissions must bind the child (root's DAC override dropped).
    needs_dac: bool = False
    #: Send the child this signal to itself just before it renames a file into the run's
    #: directory (the end of an atomic write), to see that no temporary file is left.
    signal_at_rename: int | None = None


# ---------------------------------------------------------------------------------------------
# Small writers


def write_text(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def write_bytes(path: Path, data: bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def write_json(path: Path, obj: Any) -> Path:
    return write_text(path, json.dumps(obj))


def random_bytes(n: int = 4096, seed: int = 0) -> bytes:
    return random.Random(seed).randbytes(n)


def deep_json(depth: int = DEEP, obj: bool = False) -> str:
    """Arrays (or objects) nested ``depth`` deep."""
    if obj:
        return '{"a":' * depth + "0" + "}" * depth
    return "[" * depth + "]" * depth


def rect_points(w: int, h: int) -> list[list[float]]:
    """A w x h rectangle with a boundary point every unit, counter-clockwise."""
    pts = [[float(i), 0.0] for i in range(w)] + [[float(w), float(j)] for j in range(h)]
    pts += [[float(w - i), float(h)] for i in range(w)] + [[0.0, float(h - j)] for j in range(h)]
    return pts


def ring(n: int, r: float = 1000.0) -> list[list[float]]:
    t = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    return np.c_[r * np.cos(t), r * np.sin(t)].tolist()


def geojson_polygon(rings: list[list[list[float]]]) -> dict:
    closed = [[*r, r[0]] for r in rings]
    return {"type": "Polygon", "coordinates": closed}


def feature(rings: list[list[list[float]]], name: str | None) -> dict:
    props = {} if name is None else {"name": name}
    return {"type": "Feature", "properties": props, "geometry": geojson_polygon(rings)}


def two_regions(name_a: str, name_b: str = "b") -> dict:
    """Two 2 x 2 squares side by side, one feature each."""
    a = [[0, 0], [2, 0], [2, 2], [0, 2]]
    b = [[2, 0], [4, 0], [4, 2], [2, 2]]
    return {"type": "FeatureCollection", "features": [feature([a], name_a), feature([b], name_b)]}


def symlink(link: Path, target: str) -> Path:
    os.symlink(target, link)
    return link


# ---------------------------------------------------------------------------------------------
# DXF (ezdxf)


def dxf_doc():
    import ezdxf

    return ezdxf.new()


def dxf_polyline(path: Path, points: list[tuple[float, float, float]]) -> Path:
    """A closed LWPOLYLINE of ``(x, y, bulge)`` vertices."""
    doc = dxf_doc()
    doc.modelspace().add_lwpolyline(
        [(x, y, 0, 0, b) for x, y, b in points], format="xyseb", close=True
    )
    doc.saveas(path)
    return path


def dxf_square_with_bulge(path: Path, bulge: float) -> Path:
    return dxf_polyline(path, [(0, 0, 0), (10, 0, bulge), (10, 10, 0), (0, 10, 0)])


def dxf_circle(path: Path, center: tuple[float, float], radius: float) -> Path:
    doc = dxf_doc()
    doc.modelspace().add_circle(center, radius)
    doc.saveas(path)
    return path


def dxf_lines(path: Path, segments: Iterable[tuple[tuple[float, float], tuple[float, float]]]):
    doc = dxf_doc()
    msp = doc.modelspace()
    for a, b in segments:
        msp.add_line(a, b)
    doc.saveas(path)
    return path


def dxf_line_chain(path: Path, n_lines: int = 100_000, seed: int = 0) -> Path:
    """A closed chain of ``n_lines`` LINEs in shuffled order: a strip ``(n - 3) x 5`` whose
    bottom side is made of unit LINEs (valid: at --size 1 about 5 (n - 3) elements)."""
    n = n_lines - 3
    segs = [((float(i), 0.0), (float(i + 1), 0.0)) for i in range(n)]
    segs += [((n, 0.0), (n, 5.0)), ((n, 5.0), (0.0, 5.0)), ((0.0, 5.0), (0.0, 0.0))]
    random.Random(seed).shuffle(segs)
    return dxf_lines(path, segs)


def dxf_spline(path: Path, fit_points: list[tuple[float, float]]) -> Path:
    doc = dxf_doc()
    doc.modelspace().add_spline(fit_points)
    doc.saveas(path)
    return path


def dxf_part(path: Path) -> Path:
    """An 80 x 50 plate, its right side a bulge arc, with a circular hole."""
    doc = dxf_doc()
    msp = doc.modelspace()
    corners = [(0, 0, 0, 0, 0), (80, 0, 0, 0, 0.5), (80, 50, 0, 0, 0), (0, 50, 0, 0, 0)]
    msp.add_lwpolyline(corners, format="xyseb", close=True)
    msp.add_circle((30, 25), 8)
    doc.saveas(path)
    return path


def dxf_bytes() -> bytes:
    """The bytes of a small valid DXF drawing (the plate of :func:`dxf_part`)."""
    import io

    doc = dxf_doc()
    msp = doc.modelspace()
    msp.add_lwpolyline([(0, 0, 0, 0, 0), (8, 0, 0, 0, 0.5), (8, 5, 0, 0, 0), (0, 5, 0, 0, 0)],
                       format="xyseb", close=True)  # fmt: skip
    msp.add_circle((3, 2.5), 1)
    stream = io.StringIO()
    doc.write(stream)
    return stream.getvalue().encode("utf-8")


def truncated(path: Path, fraction: float = 0.5) -> Path:
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * fraction)])
    return path


# ---------------------------------------------------------------------------------------------
# CAD (Gmsh's OCC kernel)


def cad(path: Path, build: Callable[[Any], object]) -> Path:
    """Write the shapes that ``build(gmsh.model.occ)`` makes to ``path`` (STEP, IGES or BREP by
    extension)."""
    return occ_file(path, build)


def cad_rectangle(path: Path, w: float = 4.0, h: float = 3.0) -> Path:
    return cad(path, lambda occ: occ.addRectangle(0, 0, 0, w, h))


def cad_box(path: Path) -> Path:
    return cad(path, lambda occ: occ.addBox(0, 0, 0, 1, 1, 1))


def cad_cylinder(path: Path) -> Path:
    return cad(path, lambda occ: occ.addCylinder(0, 0, 0, 0, 0, 1, 1))


def cad_overlapping(path: Path) -> Path:
    return cad(path, lambda occ: (occ.addRectangle(0, 0, 0, 4, 3), occ.addRectangle(2, 1, 0, 4, 3)))


def cad_wire(path: Path) -> Path:
    return cad(path, lambda occ: occ.addLine(occ.addPoint(0, 0, 0), occ.addPoint(1, 0, 0)))


def cad_tilted(path: Path) -> Path:
    def build(occ) -> None:
        occ.rotate([(2, occ.addRectangle(0, 0, 0, 4, 3))], 0, 0, 0, 1, 0, 0, 0.5)

    return cad(path, build)


def step_with_infinite_point(path: Path) -> Path:
    """A STEP rectangle whose first CARTESIAN_POINT has a coordinate of 1E400."""
    cad_rectangle(path)
    lines = path.read_text().splitlines()
    for k, line in enumerate(lines):
        if "CARTESIAN_POINT" in line and "(" in line:
            head, _, tail = line.rpartition("(")
            lines[k] = head + "(1.E400," + tail.split(",", 1)[1]
            break
    path.write_text("\n".join(lines) + "\n")
    return path


# ---------------------------------------------------------------------------------------------
# Gmsh scripts

GEO_RECTANGLE = 'SetFactory("OpenCASCADE");\nRectangle(1) = {0, 0, 0, 4, 3};\n'
GEO_SCRIPTS = {
    "systemcall-touch": 'SystemCall "touch pwned";\n' + GEO_RECTANGLE,
    "systemcall-touch-home": 'SystemCall "touch $HOME/pwned-home";\n' + GEO_RECTANGLE,
    "printf-to-file": GEO_RECTANGLE + 'Printf("leak") > "leak.txt";\n',
    "save": GEO_RECTANGLE + 'Save "leak.msh";\n',
    "sleep": "Sleep 100000;\n" + GEO_RECTANGLE,
    "infinite-for": "For i In {1:1e18}\n  x = i;\nEndFor\n" + GEO_RECTANGLE,
    "exit": GEO_RECTANGLE + "Exit;\n",
    "memory-hog": "x() = {1:1e10};\n" + GEO_RECTANGLE,  # a list of 10^10 numbers
}


def geo(path: Path, kind: str) -> Path:
    return write_text(path, GEO_SCRIPTS[kind])


# ---------------------------------------------------------------------------------------------
# Policy files


def shipped_policy_path() -> Path:
    return Path(str(resources.files("freemesh") / "policy_data" / "policy.npz"))


def policy_arrays() -> dict[str, np.ndarray]:
    """The shipped policy's arrays, loaded with numpy (copies)."""
    with np.load(shipped_policy_path(), allow_pickle=False) as z:
        return {k: np.array(z[k]) for k in z.files}


def header(arrays: dict[str, np.ndarray]) -> dict:
    return json.loads(bytes(arrays["header"]).decode())


def with_header(arrays: dict[str, np.ndarray], **changes: Any) -> dict[str, np.ndarray]:
    h = header(arrays) | changes
    return arrays | {"header": np.frombuffer(json.dumps(h).encode(), dtype=np.uint8)}


def save_policy(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    with open(path, "wb") as f:  # np.savez on a path would add ".npz" to another suffix
        np.savez(f, **arrays)
    return path


def damaged_policy(path: Path, damage: Callable[[dict[str, np.ndarray]], dict]) -> Path:
    return save_policy(path, damage(policy_arrays()))


def _set(name: str, value: Callable[[np.ndarray], np.ndarray]):
    return lambda a: a | {name: value(a[name])}


def _drop(name: str):
    return lambda a: {k: v for k, v in a.items() if k != name}


def _poke(value: float, name: str = "w2"):
    def damage(a: np.ndarray) -> np.ndarray:
        out = a.copy()
        out.flat[len(out.flat) // 2] = value
        return out

    return _set(name, damage)


POLICY_DAMAGES: dict[str, Callable[[dict[str, np.ndarray]], dict]] = {
    "missing-w3": _drop("w3"),
    "missing-mean": _drop("mean"),
    "missing-header": _drop("header"),
    "no-layers": lambda a: {k: v for k, v in a.items() if k[0] not in "wb"},
    "nan-weight": _poke(float("nan")),
    "inf-weight": _poke(float("inf")),
    "nan-mean": _poke(float("nan"), "mean"),
    "inf-std": _poke(float("inf"), "std"),
    # finite in float64, beyond float32: the forward pass overflows to NaN outputs
    "huge-weights": _set("w0", lambda w: np.full(w.shape, 1e300)),
    "zero-std": _set("std", np.zeros_like),
    "negative-std": _set("std", lambda s: -np.abs(s)),
    "w1-wrong-rows": _set("w1", lambda w: w[:-4]),
    "b1-wrong-length": _set("b1", lambda b: b[:-1]),
    "w2-three-dimensional": _set("w2", lambda w: w[..., None]),
    "output-width-5": lambda a: a | {"w5": a["w5"][:, :5], "b5": a["b5"][:5]},
    "mean-wrong-length": _set("mean", lambda m: m[:-1]),
    "complex-weights": _set("w0", lambda w: w.astype(np.complex64) + 1j),
    "weights-as-strings": _set("w2", lambda w: w.astype(str)),
    "mean-as-bytes": _set("mean", lambda m: m.astype("S12")),
    "header-99-rules": lambda a: with_header(a, n_rules=99),
    "header-rules-a-string": lambda a: with_header(a, n_rules="4"),
    "header-unknown-head": lambda a: with_header(a, head="telepathy"),
    "header-not-json": _set("header", lambda h: np.frombuffer(b"{not json", dtype=np.uint8)),
    "header-as-float32": _set("header", lambda h: h.astype(np.float32)),
}


def pickle_policy(path: Path) -> Path:
    """A pickle (of the arrays) named ``.npz``: np.load must not unpickle it."""
    return write_bytes(path, pickle.dumps(policy_arrays()))


def object_array_policy(path: Path) -> Path:
    arrays = policy_arrays()
    arrays["w0"] = np.array([{"evil": 1}, None], dtype=object)
    return save_policy(path, arrays)


# ---------------------------------------------------------------------------------------------
# Mesh files


def mesh_json(path: Path, nodes: Any, quads: Any, triangles: Any = (), **extra: Any) -> Path:
    data = {"nodes": nodes, "quads": quads, "triangles": list(triangles), "meta": {}} | extra
    return write_text(path, json.dumps(data))


GOOD_MESH = {
    "nodes": [[0, 0], [1, 0], [2, 0], [0, 1], [1, 1], [2, 1]],
    "quads": [[0, 1, 4, 3], [1, 2, 5, 4]],
    "triangles": [],
    "meta": {},
}


def meshio_mesh(path: Path, fmt: str) -> Path:
    """The 2-quad mesh written by meshio (``gmsh22``, ``vtu``, ``abaqus``)."""
    import meshio

    points = np.c_[np.array(GOOD_MESH["nodes"], dtype=float), np.zeros(6)]
    m = meshio.Mesh(points, [("quad", np.array(GOOD_MESH["quads"]))])
    kwargs = {"binary": False} if fmt == "gmsh22" else {}
    meshio.write(path, m, file_format=fmt, **kwargs)
    return path


INP_MISSING_NODE = """*NODE
1, 0.0, 0.0
2, 1.0, 0.0
3, 1.0, 1.0
*ELEMENT, TYPE=CPS4
1, 1, 2, 3, 99
"""


# ---------------------------------------------------------------------------------------------
# Checks of a successful run (called with the run's result and its directory)


def strict_json(text: str) -> Any:
    """``json.loads`` that refuses NaN and Infinity (not JSON)."""

    def refuse(token: str) -> None:
        raise ValueError(f"{token} is not JSON")

    return json.loads(text, parse_constant=refuse)


def quality_json(result: Any, work: Path) -> dict:
    q = strict_json(result.stdout)
    assert isinstance(q, dict) and list(q) == list(QUALITY_KEYS), result.stdout
    for key, value in q.items():
        assert value is None or (isinstance(value, int | float) and math.isfinite(value)), key
    return q


def quality_json_no_quads(result: Any, work: Path) -> None:
    q = quality_json(result, work)
    assert q["quads"] == 0 and q["triangles"] == 1, q
    missing = {k: q[k] for k in QUAD_MEANS if q[k] is not None}
    assert not missing, f"means over no quads must be null: {missing}"


def mesh_output(name: str, all_quad: bool = True) -> Check:
    """The output is a FreeMesh JSON mesh with elements (quads only when ``all_quad``), finite
    nodes and valid indices."""

    def check(result: Any, work: Path) -> None:
        data = strict_json((work / name).read_text())
        nodes = np.asarray(data["nodes"], dtype=float).reshape(-1, 2)
        elements = [np.asarray(data[k], dtype=np.int64).ravel() for k in ("quads", "triangles")]
        assert len(data["quads"]) > 0 if all_quad else len(data["quads"]) + len(data["triangles"])
        if all_quad:
            assert data["triangles"] == [], "an all-quad mesh has no triangles"
        assert np.isfinite(nodes).all(), "non-finite node coordinates"
        for e in elements:
            assert ((e >= 0) & (e < len(nodes))).all(), "element index out of range"

    return check


def summary_is_finite(result: Any, work: Path) -> None:
    """A check that says ok does not report an infinite or undefined area or length."""
    low = result.stdout.lower()
    assert "ok" in low and "inf" not in low and "nan" not in low, result.stdout


def png_output(name: str) -> Check:
    def check(result: Any, work: Path) -> None:
        assert (work / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    return check


def msh_regions_round_trip(result: Any, work: Path) -> None:
    from freemesh.io.mesh_files import read_mesh

    lines = (work / "r.msh").read_text(encoding="utf-8", errors="replace").splitlines()
    assert lines.count("$EndPhysicalNames") == 1, "the region name broke the PhysicalNames block"
    assert lines.count("$Nodes") == 1, "the region name injected a $Nodes section"
    back = read_mesh(work / "r.msh")
    assert back.meta.get("regions") == [MSH_INJECTION, "b"], back.meta


def name_on_one_line(result: Any, work: Path) -> None:
    """The summary's first line names the domain and says ok: a newline in the name did not
    split it."""
    first = result.stdout.splitlines()[0]
    assert first.startswith("domain '") and first.endswith("': ok"), result.stdout


def trusted_exit(result: Any, work: Path) -> None:
    """A trusted script that calls Exit: a mesh, or a refusal, never a silent success."""
    if result.code == 0:
        mesh_output("m.json")(result, work)


# ---------------------------------------------------------------------------------------------
# The catalogue


def _case(
    id: str, make: Callable[[Path], object], *argv: str, kind: str | None = None, **kw: Any
) -> Case:
    return Case(id=id, kind=kind or id.split("-", 1)[0], make=make, argv=tuple(argv), **kw)


def _text(name: str, text: str) -> Callable[[Path], Path]:
    return lambda d: write_text(d / name, text)


def _bytes(name: str, data: bytes) -> Callable[[Path], Path]:
    return lambda d: write_bytes(d / name, data)


def _json(name: str, obj: Any) -> Callable[[Path], Path]:
    return lambda d: write_json(d / name, obj)


def _all(*makers: Callable[[Path], object]) -> Callable[[Path], None]:
    def make(d: Path) -> None:
        for m in makers:
            m(d)

    return make


def _precious(name: str) -> Callable[[Path], Path]:
    """An existing file at the output path, which a refused run must leave as it is."""
    return _text(name, "precious\n")


def _fifo(name: str) -> Callable[[Path], None]:
    return lambda d: os.mkfifo(d / name)


def _readonly_dir(name: str) -> Callable[[Path], None]:
    def make(d: Path) -> None:
        (d / name).mkdir()
        (d / name).chmod(0o555)

    return make


def domain_json_cases() -> list[Case]:
    big = "1" + "0" * 4999
    long_decimal = "1." + "1234567890" * 500
    cases = [
        ("missing-file", lambda d: None, "nope.json"),
        ("empty-file", _text("d.json", ""), "d.json"),
        ("not-utf8", _bytes("d.json", b"[[0, 0], [\xff\xfe, 0]]"), "d.json"),
        ("truncated", _text("d.json", json.dumps(SQUARE)[:-7]), "d.json"),
        ("scalar-string", _json("d.json", "square"), "d.json"),
        ("empty-list", _json("d.json", []), "d.json"),
        ("three-points", _json("d.json", SQUARE[:3]), "d.json"),
        ("nan-literal", _text("d.json", "[[0, 0], [4, 0], [4, NaN], [0, 4]]"), "d.json"),
        ("infinity-literal", _text("d.json", "[[0, 0], [Infinity, 0], [4, 4], [0, 4]]"), "d.json"),
        ("1e400-overflows", _text("d.json", "[[0, 0], [1e400, 0], [4, 4], [0, 4]]"), "d.json"),
        ("5000-digit-integer", _text("d.json", f"[[0, 0], [{big}, 0], [4, 4], [0, 4]]"), "d.json"),
        ("bool-coordinate", _text("d.json", "[[0, 0], [true, 0], [4, 4], [0, 4]]"), "d.json"),
        ("string-coordinate", _text("d.json", '[[0, 0], ["4", 0], [4, 4], [0, 4]]'), "d.json"),
        ("point-of-three-numbers", _json("d.json", [[*p, 0] for p in SQUARE]), "d.json"),
        ("point-of-one-number", _json("d.json", [[0, 0], [4], [4, 4], [0, 4]]), "d.json"),
        ("bowtie", _json("d.json", BOWTIE), "d.json"),
        ("collinear-zero-area", _json("d.json", [[0, 0], [1, 0], [2, 0], [3, 0]]), "d.json"),
        ("all-points-equal", _json("d.json", [[1, 1]] * 6), "d.json"),
        (
            "hole-outside",
            _json("d.json", {"outer": SQUARE, "holes": [[[5, 5], [6, 5], [6, 6], [5, 6]]]}),
            "d.json",
        ),
        (
            "hole-crossing",
            _json("d.json", {"outer": SQUARE, "holes": [[[3, 1], [5, 1], [5, 2], [3, 2]]]}),
            "d.json",
        ),
        ("hole-equals-outer", _json("d.json", {"outer": SQUARE, "holes": [SQUARE]}), "d.json"),
        (
            "hole-of-two-points",
            _json("d.json", {"outer": SQUARE, "holes": [[[1, 1], [2, 2]]]}),
            "d.json",
        ),
        ("holes-not-a-list", _json("d.json", {"outer": SQUARE, "holes": 5}), "d.json"),
        ("outer-missing", _json("d.json", {"name": "x", "holes": []}), "d.json"),
        ("name-not-a-string", _json("d.json", {"name": 5, "outer": SQUARE}), "d.json"),
        ("unknown-key", _json("d.json", {"outer": SQUARE, "hole": []}), "d.json"),
        ("nested-1e5-deep-arrays", _text("d.json", deep_json()), "d.json"),
        ("nested-1e5-deep-objects", _text("d.json", deep_json(obj=True)), "d.json"),
        ("input-is-a-directory", lambda d: (d / "d.json").mkdir(), "d.json"),
    ]
    out = [_case(f"json-{k}", make, "check", arg) for k, make, arg in cases]
    out += [  # hangs or floods when read blindly: run first
        _case("json-input-is-a-fifo", _fifo("d.json"), "check", "d.json", heavy=True),
        _case(
            "json-input-is-dev-zero",
            lambda d: symlink(d / "d.json", "/dev/zero"),
            "check",
            "d.json",
            heavy=True,
        ),
    ]
    out += [
        _case(
            "json-utf8-bom",
            _bytes("d.json", b"\xef\xbb\xbf" + json.dumps(SQUARE).encode()),
            "check",
            "d.json",
            codes=(0, 2),
        ),
        _case(
            "json-5000-digit-decimal-is-valid",
            _text("d.json", f"[[0, 0], [{long_decimal}, 0], [{long_decimal}, 4], [0, 4]]"),
            "check",
            "d.json",
            codes=(0,),
        ),
        _case(
            "json-square-1e308-check",
            _json("d.json", [[0, 0], [1e308, 0], [1e308, 1e308], [0, 1e308]]),
            "check",
            "d.json",
            codes=(0, 2),
            check=summary_is_finite,
        ),
        _case(
            "json-square-1e308-baseline-delquad",
            _json("d.json", [[0, 0], [1e308, 0], [1e308, 1e308], [0, 1e308]]),
            "baseline",
            "d.json",
            "--method",
            "delquad",
            "-o",
            "m.json",
            codes=(0, 2),
            outputs=("m.json",),
            check=mesh_output("m.json", all_quad=False),
        ),
        _case(
            "json-square-1e308-mesh",
            _json("d.json", [[0, 0], [1e308, 0], [1e308, 1e308], [0, 1e308]]),
            "mesh",
            "d.json",
            "-o",
            "m.json",
            codes=(0, 2),
            outputs=("m.json",),
            check=mesh_output("m.json"),
        ),
        _case(
            "json-square-1e-300-check",
            _json("d.json", [[0, 0], [1e-300, 0], [1e-300, 1e-300], [0, 1e-300]]),
            "check",
            "d.json",
            codes=(0, 2),
            check=summary_is_finite,
        ),
        _case(
            "json-ring-of-1e5-points-check",
            _json("d.json", {"name": "ring", "outer": ring(100_000)}),
            "check",
            "d.json",
            codes=(0,),
            heavy=True,
        ),
        _case(
            "json-consecutive-duplicate-warns",
            _json("d.json", [[0, 0], [4, 0], [4, 0], [4, 4], [0, 4]]),
            "check",
            "d.json",
            codes=(0,),
            check=lambda r, w: _one_warning(r),
        ),
        _case(
            "json-odd-boundary-error-prints-no-warning",
            # A duplicate point (a warning when accepted) and an odd boundary, refused.
            _json("d.json", [[0, 0], [2, 0], [2, 0], [2, 1], [1, 1.5], [0, 1]]),
            "check",
            "d.json",
            "--odd-boundary",
            "error",
            error_has=("odd",),
        ),
        _case(
            "json-duplicates-then-bowtie-prints-no-warning",
            _json("d.json", [[0, 0], [1, 1], [1, 1], [1, 0], [0, 1]]),
            "check",
            "d.json",
        ),
        _case(
            "json-mesh-bowtie-keeps-precious-output",
            _all(_json("d.json", BOWTIE), _precious("m.json")),
            "mesh",
            "d.json",
            "-o",
            "m.json",
        ),
        _case(
            "json-name-with-terminal-codes-check",
            _json("d.json", {"name": ESC_NAME, "outer": SQUARE}),
            "check",
            "d.json",
            codes=(0,),
            printable_stdout=True,
        ),
        _case(
            "json-name-with-newline-check",
            _json("d.json", {"name": "two\nlines\r\u2028", "outer": SQUARE}),
            "check",
            "d.json",
            codes=(0,),
            printable_stdout=True,
            check=name_on_one_line,
        ),
        _case(
            "json-missing-file-named-with-terminal-codes",
            lambda d: None,
            "check",
            "\x1b[2J\nnope.json",
        ),
    ]
    return out


def geojson_cases() -> list[Case]:
    big = "1" + "0" * 4999
    sq = geojson_polygon([SQUARE])
    cases = [
        ("not-json", _text("g.geojson", '{"type": "Polygon", "coordinates": [[[0, 0],')),
        ("not-utf8", _bytes("g.geojson", b'{"type": "\xff\xfePolygon"}')),
        ("no-type", _json("g.geojson", {"coordinates": sq["coordinates"]})),
        ("unknown-type", _json("g.geojson", {"type": "Blob", "coordinates": []})),
        ("linestring", _json("g.geojson", {"type": "LineString", "coordinates": SQUARE})),
        ("polygon-empty-coordinates", _json("g.geojson", {"type": "Polygon", "coordinates": []})),
        (
            "polygon-nan",
            _text(
                "g.geojson",
                '{"type": "Polygon", "coordinates": [[[0,0],[4,0],[4,NaN],[0,4],[0,0]]]}',
            ),
        ),
        (
            "polygon-string-coordinates",
            _json("g.geojson", {"type": "Polygon", "coordinates": [[["a", "b"]] * 4]}),
        ),
        (
            "polygon-5000-digit-coordinate",
            _text(
                "g.geojson",
                f'{{"type": "Polygon", "coordinates": [[[0,0],[{big},0],[4,4],[0,4],[0,0]]]}}',
            ),
        ),
        ("ring-of-two-points", _json("g.geojson", geojson_polygon([[[0, 0], [1, 1]]]))),
        ("bowtie", _json("g.geojson", geojson_polygon([BOWTIE]))),
        (
            "multipolygon-overlapping",
            _json(
                "g.geojson",
                {
                    "type": "MultiPolygon",
                    "coordinates": [
                        geojson_polygon([SQUARE])["coordinates"],
                        geojson_polygon([[[2, 2], [6, 2], [6, 6], [2, 6]]])["coordinates"],
                    ],
                },
            ),
        ),
        (
            "feature-null-geometry",
            _json("g.geojson", {"type": "Feature", "properties": {}, "geometry": None}),
        ),
        ("featurecollection-empty", _json("g.geojson", {"type": "FeatureCollection"})),
        (
            "features-not-a-list",
            _json("g.geojson", {"type": "FeatureCollection", "features": 5}),
        ),
        (
            "feature-is-a-string",
            _json("g.geojson", {"type": "FeatureCollection", "features": ["Polygon"]}),
        ),
        (
            "properties-not-an-object",
            _json("g.geojson", {"type": "Feature", "properties": 5, "geometry": sq}),
        ),
        (
            "geometrycollection",
            _json("g.geojson", {"type": "GeometryCollection", "geometries": [sq]}),
        ),
        ("nested-1e5-deep", _text("g.geojson", deep_json())),
    ]
    out = [_case(f"geojson-{k}", make, "check", "g.geojson") for k, make in cases]
    out += [
        _case(
            "geojson-region-name-with-terminal-codes-check",
            _json("g.geojson", two_regions(ESC_NAME)),
            "check",
            "g.geojson",
            codes=(0,),
            printable_stdout=True,
        ),
        _case(
            "geojson-region-name-ends-physicalnames-in-msh",
            _json("g.geojson", two_regions(MSH_INJECTION)),
            "mesh",
            "g.geojson",
            "-o",
            "r.msh",
            codes=(0,),
            outputs=("r.msh",),
            check=msh_regions_round_trip,
        ),
        _case(
            "geojson-square-1e308-check",
            _json("g.geojson", geojson_polygon([[[0, 0], [1e308, 0], [1e308, 1e308], [0, 1e308]]])),
            "check",
            "g.geojson",
            codes=(0, 2),
            check=summary_is_finite,
        ),
    ]
    return out


def wkt_cases() -> list[Case]:
    big = "1" + "0" * 4999
    cases = {
        "garbage": "this is not WKT",
        "empty-file": "",
        "linestring": "LINESTRING (0 0, 4 0, 4 4)",
        "polygon-empty": "POLYGON EMPTY",
        "nan": "POLYGON ((0 0, 4 0, nan 4, 0 4, 0 0))",
        "inf": "POLYGON ((0 0, 4 0, inf 4, 0 4, 0 0))",
        "bowtie": "POLYGON ((0 0, 1 1, 1 0, 0 1, 0 0))",
        "truncated": "POLYGON ((0 0, 4 0, 4",
        "geometrycollection": "GEOMETRYCOLLECTION (POLYGON ((0 0, 4 0, 4 4, 0 4, 0 0)))",
        "5000-digit-coordinate": f"POLYGON ((0 0, {big} 0, 4 4, 0 4, 0 0))",
        "ring-of-two-points": "POLYGON ((0 0, 1 1, 0 0))",
    }
    out = [_case(f"wkt-{k}", _text("p.wkt", v), "check", "p.wkt") for k, v in cases.items()]
    out.append(
        _case("wkt-not-utf8", _bytes("p.wkt", b"POLYGON ((0 0, \xff\xfe 0))"), "check", "p.wkt")
    )
    return out


def dxf_cases() -> list[Case]:
    size = ("--size", "1")
    return [
        _case("dxf-bulge-1e300", lambda d: dxf_square_with_bulge(d / "p.dxf", 1e300),
              "check", "p.dxf", *size),
        _case("dxf-bulge-nan", lambda d: dxf_square_with_bulge(d / "p.dxf", math.nan),
              "check", "p.dxf", *size),
        _case("dxf-bulge-inf", lambda d: dxf_square_with_bulge(d / "p.dxf", math.inf),
              "check", "p.dxf", *size),
        _case("dxf-spline-four-coincident-fit-points",
              lambda d: dxf_spline(d / "p.dxf", [(1, 1)] * 4), "check", "p.dxf", *size),
        _case("dxf-circle-r1e6-at-size-0.01",
              lambda d: dxf_circle(d / "p.dxf", (0, 0), 1e6), "check", "p.dxf", "--size", "0.01",
              error_has=("more than",)),
        _case("dxf-circle-r1e300", lambda d: dxf_circle(d / "p.dxf", (0, 0), 1e300),
              "check", "p.dxf", *size),
        _case("dxf-circle-radius-zero", lambda d: dxf_circle(d / "p.dxf", (0, 0), 0.0),
              "check", "p.dxf", *size),
        _case("dxf-circle-negative-radius", lambda d: dxf_circle(d / "p.dxf", (0, 0), -5.0),
              "check", "p.dxf", *size),
        _case("dxf-circle-nan-radius", lambda d: dxf_circle(d / "p.dxf", (0, 0), math.nan),
              "check", "p.dxf", *size),
        _case("dxf-circle-nan-centre", lambda d: dxf_circle(d / "p.dxf", (math.nan, 0), 5.0),
              "check", "p.dxf", *size),
        _case("dxf-size-5-size-max-1e-5",
              lambda d: dxf_circle(d / "p.dxf", (0, 0), 10.0),
              "check", "p.dxf", "--size", "5", "--size-max", "1e-5"),
        _case("dxf-100k-line-closed-chain",
              lambda d: dxf_line_chain(d / "p.dxf"), "check", "p.dxf", *size,
              codes=(0,), heavy=True),
        _case("dxf-line-chain-nan-end",
              lambda d: dxf_lines(d / "p.dxf", [((0, 0), (4, 0)), ((4, 0), (4, math.nan)),
                                               ((4, math.nan), (0, 0))]),
              "check", "p.dxf", *size),
        _case("dxf-open-chain",
              lambda d: dxf_lines(d / "p.dxf", [((0, 0), (4, 0)), ((4, 0), (4, 4))]),
              "check", "p.dxf", *size),
        _case("dxf-two-point-polyline",
              lambda d: dxf_polyline(d / "p.dxf", [(0, 0, 0), (4, 0, 0)]),
              "check", "p.dxf", *size),
        _case("dxf-self-intersecting-polyline",
              lambda d: dxf_polyline(d / "p.dxf", [(x, y, 0) for x, y in BOWTIE]),
              "check", "p.dxf", *size),
        _case("dxf-disjoint-contours",
              lambda d: dxf_lines(d / "p.dxf", [((0, 0), (1, 0)), ((1, 0), (1, 1)),
                                               ((1, 1), (0, 0)), ((5, 5), (6, 5)),
                                               ((6, 5), (6, 6)), ((6, 6), (5, 5))]),
              "check", "p.dxf", *size),
        _case("dxf-no-entities", lambda d: dxf_doc().saveas(d / "p.dxf"),
              "check", "p.dxf", *size),
        _case("dxf-truncated", lambda d: truncated(dxf_part(d / "p.dxf")),
              "check", "p.dxf", *size),
        _case("dxf-garbage-text", _text("p.dxf", "0\nSECTION\n2\nENTITIES\n0\nLINE\n10\nx\n"),
              "check", "p.dxf", *size),
        _case("dxf-empty-file", _text("p.dxf", ""), "check", "p.dxf", *size),
        _case("dxf-random-bytes", _bytes("p.dxf", random_bytes()), "check", "p.dxf", *size),
        _case("dxf-without-size", lambda d: dxf_part(d / "p.dxf"), "check", "p.dxf",
              error_has=("--size",)),
        _case("dxf-part-mesh-is-valid", lambda d: dxf_part(d / "p.dxf"),
              "mesh", "p.dxf", "--size", "4", "-o", "m.json",
              codes=(0,), outputs=("m.json",), check=mesh_output("m.json")),
    ]  # fmt: skip


def cad_cases() -> list[Case]:
    size = ("--size", "0.5")
    return [
        _case("cad-step-rectangle-is-valid", lambda d: cad_rectangle(d / "p.step"),
              "check", "p.step", *size, codes=(0,)),
        _case("cad-iges-rectangle-is-valid", lambda d: cad_rectangle(d / "p.iges"),
              "check", "p.iges", *size, codes=(0,)),
        _case("cad-brep-rectangle-is-valid", lambda d: cad_rectangle(d / "p.brep"),
              "check", "p.brep", *size, codes=(0,)),
        _case("cad-step-tilted-plane-warns", lambda d: cad_tilted(d / "p.step"),
              "check", "p.step", *size, codes=(0,),
              check=lambda r, w: _one_warning(r)),
        _case("cad-step-tilted-plane-refused-prints-no-warning",
              lambda d: cad_tilted(d / "p.step"), "check", "p.step", "--size", "1e-4",
              error_has=("more than",)),
        _case("cad-step-strip-1e6-by-1e-6-at-size-0.01",
              lambda d: cad_rectangle(d / "p.step", 1e6, 1e-6),
              "mesh", "p.step", "--size", "0.01", "-o", "m.json", error_has=("more than",)),
        _case("cad-step-without-size", lambda d: cad_rectangle(d / "p.step"), "check", "p.step",
              error_has=("--size",)),
        _case("cad-step-box-solid", lambda d: cad_box(d / "p.step"), "check", "p.step", *size),
        _case("cad-step-cylinder", lambda d: cad_cylinder(d / "p.step"),
              "check", "p.step", *size),
        _case("cad-step-overlapping-faces", lambda d: cad_overlapping(d / "p.step"),
              "check", "p.step", *size),
        _case("cad-step-wire-only", lambda d: cad_wire(d / "p.step"), "check", "p.step", *size),
        _case("cad-step-coordinate-1e400", lambda d: step_with_infinite_point(d / "p.step"),
              "check", "p.step", *size),
        _case("cad-step-truncated", lambda d: truncated(cad_rectangle(d / "p.step")),
              "check", "p.step", *size),
        _case("cad-step-garbage", _text("p.step", "ISO-10303-21;\nHEADER;\nnonsense\n"),
              "check", "p.step", *size),
        _case("cad-step-empty", _text("p.step", ""), "check", "p.step", *size),
        _case("cad-step-random-bytes", _bytes("p.step", random_bytes(seed=1)),
              "check", "p.step", *size),
        _case("cad-iges-truncated", lambda d: truncated(cad_rectangle(d / "p.iges")),
              "check", "p.iges", *size),
        _case("cad-brep-garbage", _text("p.brep", "DBRep_DrawableShape\n\nCASCADE Topology\n"),
              "check", "p.brep", *size),
    ]  # fmt: skip


def _one_warning(result: Any) -> None:
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: "), result.stderr


def geo_cases() -> list[Case]:
    refuse = {"error_has": ("trust-script",)}
    trusted = {"error_lacks": ("unrecognized", "usage")}
    size = ("--size", "0.5")
    out = [
        _case(
            f"geo-{kind}-refused-by-check",
            lambda d, k=kind: geo(d / "s.geo", k),
            "check",
            "s.geo",
            *size,
            **refuse,
        )
        for kind in GEO_SCRIPTS
    ]
    out += [
        _case(
            f"geo-{kind}-refused-by-mesh",
            lambda d, k=kind: geo(d / "s.geo", k),
            "mesh",
            "s.geo",
            *size,
            "-o",
            "m.json",
            **refuse,
        )
        for kind in ("systemcall-touch",)
    ]
    out += [
        _case("geo-trusted-rectangle-meshes", _text("s.geo", GEO_RECTANGLE),
              "mesh", "s.geo", "--trust-script", *size, "-o", "m.json",
              codes=(0,), outputs=("m.json",), check=mesh_output("m.json")),
        _case("geo-trusted-infinite-for-is-stopped", lambda d: geo(d / "s.geo", "infinite-for"),
              "check", "s.geo", "--trust-script", *size, heavy=True, **trusted),
        _case("geo-trusted-memory-hog-is-stopped", lambda d: geo(d / "s.geo", "memory-hog"),
              "check", "s.geo", "--trust-script", *size, heavy=True, **trusted),
        _case("geo-trusted-exit", lambda d: geo(d / "s.geo", "exit"),
              "mesh", "s.geo", "--trust-script", *size, "-o", "m.json",
              codes=(0, 2), outputs=("m.json",), check=trusted_exit, **trusted),
        _case("geo-in-a-batch-is-not-run",
              _all(lambda d: geo(d / "s.geo", "systemcall-touch"), _json("good.json", SQUARE)),
              "mesh", "good.json", "s.geo", *size, "-o", "out", "--quiet",
              codes=(1,), outputs=("out/good.json",), check=_batch_one_error("s.geo")),
    ]  # fmt: skip
    return out


def _batch_one_error(name: str) -> Check:
    def check(result: Any, work: Path) -> None:
        errors = [ln for ln in result.stderr.splitlines() if ln.startswith("error:")]
        assert len(errors) == 1 and name in errors[0], result.stderr

    return check


POLICY_DOMAIN = rect_points(5, 3)


def policy_cases() -> list[Case]:
    def run(make: Callable[[Path], object], **kw: Any) -> dict:
        return {
            "make": _all(_json("d.json", POLICY_DOMAIN), make),
            "argv": ("mesh", "d.json", "-o", "m.json", "--model", "p.npz"),
        } | kw

    specs: dict[str, dict] = {
        "random-bytes": run(_bytes("p.npz", random_bytes(seed=3))),
        "empty-file": run(_text("p.npz", "")),
        "pickle-file": run(lambda d: pickle_policy(d / "p.npz")),
        "object-array": run(lambda d: object_array_policy(d / "p.npz")),
        "truncated": run(lambda d: truncated(save_policy(d / "p.npz", policy_arrays()), 0.6)),
        "directory": run(lambda d: (d / "p.npz").mkdir()),
        "missing-file": run(lambda d: None),
    }
    specs |= {
        name: run(lambda d, dmg=damage: damaged_policy(d / "p.npz", dmg))
        for name, damage in POLICY_DAMAGES.items()
    }
    specs["nan-weight-keeps-precious-output"] = run(
        _all(lambda d: damaged_policy(d / "p.npz", POLICY_DAMAGES["nan-weight"]),
             _precious("m.json"))
    )  # fmt: skip
    out = [_case(f"npz-{name}", s["make"], *s["argv"]) for name, s in specs.items()]
    out.append(
        _case(
            "npz-copy-of-shipped-is-valid",
            _all(
                _json("d.json", POLICY_DOMAIN), lambda d: save_policy(d / "p.npz", policy_arrays())
            ),
            "mesh",
            "d.json",
            "-o",
            "m.json",
            "--model",
            "p.npz",
            codes=(0,),
            outputs=("m.json",),
            check=mesh_output("m.json"),
        )
    )
    return out


def mesh_file_cases() -> list[Case]:
    degenerate = {
        "nodes": [[0, 0], [1, 0], [2, 0], [3, 0], [0, 1], [1, 1]],
        "quads": [[0, 1, 2, 3], [0, 1, 5, 4]],
    }
    q = ("quality", "m.json", "--json")
    good = _json("m.json", GOOD_MESH)
    cases = [
        ("quality-json-quad-index-1e23",
         lambda d: mesh_json(d / "m.json", GOOD_MESH["nodes"], [[0, 1, 4, 1e23]]), q),
        ("quality-json-quad-index-10-to-the-23",
         _text("m.json", '{"nodes": [[0,0],[1,0],[1,1],[0,1]], "quads": '
                         '[[0, 1, 2, 100000000000000000000000]], "triangles": []}'), q),
        ("quality-json-negative-index",
         lambda d: mesh_json(d / "m.json", GOOD_MESH["nodes"], [[0, 1, 4, -1]]), q),
        ("quality-json-nan-node",
         _text("m.json", '{"nodes": [[0,0],[1,0],[1,NaN],[0,1]], "quads": [[0,1,2,3]]}'), q),
        ("quality-json-nodes-not-a-list",
         lambda d: mesh_json(d / "m.json", "nodes", [[0, 1, 2, 3]]), q),
        ("quality-json-quads-three-wide",
         lambda d: mesh_json(d / "m.json", GOOD_MESH["nodes"], [[0, 1, 4]]), q),
        ("quality-json-quad-region-out-of-range",
         lambda d: mesh_json(d / "m.json", GOOD_MESH["nodes"], GOOD_MESH["quads"],
                             quad_region=[0, 7], meta={"regions": ["a"]}), q),
        ("quality-json-not-json", _text("m.json", '{"nodes": [[0, 0]'), q),
        ("quality-json-nested-1e5-deep", _text("m.json", deep_json()), q),
        ("quality-missing-file", lambda d: None, q),
        ("quality-input-is-a-directory", lambda d: (d / "m.json").mkdir(), q),
        ("quality-msh-random-bytes", _bytes("m.msh", random_bytes(seed=4)), ("quality", "m.msh")),
        ("quality-msh-truncated", lambda d: truncated(meshio_mesh(d / "m.msh", "gmsh22"), 0.7),
         ("quality", "m.msh")),
        ("quality-msh-garbage-header", _text("m.msh", "$MeshFormat\n9.9 7 8\n$EndMeshFormat\n"),
         ("quality", "m.msh")),
        ("quality-vtu-random-bytes", _bytes("m.vtu", random_bytes(seed=5)), ("quality", "m.vtu")),
        ("quality-vtu-truncated", lambda d: truncated(meshio_mesh(d / "m.vtu", "vtu"), 0.6),
         ("quality", "m.vtu")),
        ("quality-inp-garbage", _text("m.inp", "*NODE\n1, a, b\n*ELEMENT, TYPE=CPS4\n1, 1\n"),
         ("quality", "m.inp")),
        ("quality-inp-missing-node", _text("m.inp", INP_MISSING_NODE), ("quality", "m.inp")),
        ("plot-msh-random-bytes", _bytes("m.msh", random_bytes(seed=6)),
         ("plot", "m.msh", "-o", "p.png")),
        ("plot-json-nan-node",
         _text("m.json", '{"nodes": [[0,0],[1,0],[1,NaN],[0,1]], "quads": [[0,1,2,3]]}'),
         ("plot", "m.json", "-o", "p.png")),
        ("plot-unknown-output-format", good, ("plot", "m.json", "-o", "p.jpg")),
    ]  # fmt: skip
    out = [_case(k, make, *argv) for k, make, argv in cases]
    out += [
        _case("quality-json-degenerate-quads", _json("m.json", degenerate), *q,
              codes=(0,), check=quality_json),
        _case("quality-json-repeated-node-quad",
              lambda d: mesh_json(d / "m.json", GOOD_MESH["nodes"], [[0, 1, 1, 3]]), *q,
              codes=(0,), check=quality_json),
        _case("quality-json-triangles-only-gives-null",
              lambda d: mesh_json(d / "m.json", [[0, 0], [1, 0], [0, 1]], [], [[0, 1, 2]]), *q,
              codes=(0,), check=quality_json_no_quads),
        _case("quality-json-coordinates-1e308",
              lambda d: mesh_json(d / "m.json", [[0, 0], [1e308, 0], [1e308, 1e308], [0, 1e308]],
                                  [[0, 1, 2, 3]]), *q,
              codes=(0,), check=quality_json),
        _case("quality-json-empty-mesh", lambda d: mesh_json(d / "m.json", [], []), *q,
              codes=(0, 2), check=quality_json),
        _case("quality-msh-written-by-meshio-is-valid",
              lambda d: meshio_mesh(d / "m.msh", "gmsh22"), "quality", "m.msh", "--json",
              codes=(0,), check=quality_json),
        _case("plot-json-degenerate-quads", _json("m.json", degenerate),
              "plot", "m.json", "-o", "p.png",
              codes=(0,), outputs=("p.png",), check=png_output("p.png")),
        _case("plot-output-symlink-to-the-mesh",
              _all(good, lambda d: symlink(d / "p.png", "m.json")),
              "plot", "m.json", "-o", "p.png"),
    ]  # fmt: skip
    return [replace(c, kind="meshfile") for c in out]


def cli_cases() -> list[Case]:
    sq = _json("d.json", SQUARE)
    two = _all(_json("a.json", rect_points(3, 2)), _json("b.json", rect_points(2, 2)))
    check_size = [  # (name, flags, a word the error names)
        ("size-zero", ("--size", "0"), "--size"),
        ("size-negative", ("--size", "-1"), "--size"),
        ("size-nan", ("--size", "nan"), "--size"),
        ("size-inf", ("--size", "inf"), "--size"),
        ("size-1e-300", ("--size", "1e-300"), "--size"),
        ("size-not-a-number", ("--size", "four"), "--size"),
        ("size-5-size-max-1e-5", ("--size", "5", "--size-max", "1e-5"), "--size"),
        ("size-min-above-size-max", ("--size", "1", "--size-min", "2", "--size-max", "0.5"),
         "--size"),
        ("size-min-nan", ("--size", "1", "--size-min", "nan"), "--size-min"),
        ("size-max-inf", ("--size", "1", "--size-max", "inf"), "--size-max"),
        ("size-min-without-size", ("--size-min", "1"), "--size"),
        ("odd-boundary-bad-value", ("--odd-boundary", "maybe"), "--odd-boundary"),
    ]  # fmt: skip
    out = [
        _case(f"cli-{name}", sq, "check", "d.json", *flags, error_has=(word,))
        for name, flags, word in check_size
    ]
    mesh = ("mesh", "d.json")
    out += [
        _case("cli-mesh-size-0-keeps-precious-output", _all(sq, _precious("m.json")),
              *mesh, "--size", "0", "-o", "m.json"),
        _case("cli-mesh-size-1e300-is-valid", sq, *mesh, "--size", "1e300", "-o", "m.json",
              codes=(0,), outputs=("m.json",), check=mesh_output("m.json")),
        _case("cli-output-unknown-extension", sq, *mesh, "-o", "m.stl"),
        _case("cli-output-no-extension", sq, *mesh, "-o", "m"),
        _case("cli-output-equals-input", sq, *mesh, "-o", "d.json"),
        _case("cli-output-equals-input-other-spelling", _all(sq, lambda d: (d / "sub").mkdir()),
              *mesh, "-o", "./sub/../d.json"),
        _case("cli-output-symlink-to-input", _all(sq, lambda d: symlink(d / "l.json", "d.json")),
              *mesh, "-o", "l.json"),
        _case("cli-output-hardlink-to-input", _all(sq, lambda d: os.link(d / "d.json",
                                                                         d / "h.json")),
              *mesh, "-o", "h.json"),
        _case("cli-output-equals-model", _all(sq, _precious("p.json")),
              *mesh, "--model", "p.json", "-o", "p.json"),
        _case("cli-baseline-output-equals-input", sq,
              "baseline", "d.json", "--method", "delquad", "-o", "d.json"),
        _case("cli-output-missing-directory", sq, *mesh, "-o", "nodir/m.json"),
        _case("cli-output-unwritable-directory", _all(sq, _readonly_dir("ro")),
              *mesh, "-o", "ro/m.json", needs_dac=True),
        _case("cli-batch-output-unwritable-directory", _all(two, _readonly_dir("ro")),
              "mesh", "a.json", "b.json", "-o", "ro", needs_dac=True),
        _case("cli-output-parent-is-a-file", _all(sq, _precious("f.txt")),
              *mesh, "-o", "f.txt/m.json"),
        _case("cli-output-is-a-directory", _all(sq, lambda d: (d / "m.json").mkdir()),
              *mesh, "-o", "m.json"),
        _case("cli-seed-not-an-integer", sq, *mesh, "--seed", "1.5", "-o", "m.json"),
        _case("cli-seed-negative", sq, *mesh, "--seed", "-1", "-o", "m.json",
              codes=(0, 2), outputs=("m.json",)),
        _case("cli-seed-huge", sq, *mesh, "--seed", "9" * 40, "-o", "m.json",
              codes=(0, 2), outputs=("m.json",)),
        _case("cli-baseline-fullquad-is-valid", _json("d.json", rect_points(4, 3)),
              "baseline", "d.json", "--method", "fullquad", "-o", "m.json",
              codes=(0,), outputs=("m.json",)),
        _case("cli-batch-jobs-zero", two, "mesh", "a.json", "b.json", "-o", "out", "--jobs", "0",
              error_has=("--jobs",)),
        _case("cli-batch-format-unknown", two,
              "mesh", "a.json", "b.json", "-o", "out", "--format", "stl"),
        _case("cli-batch-output-is-the-inputs-folder", two, "mesh", "a.json", "b.json", "-o", "."),
        _case("cli-batch-output-is-the-inputs-folder-by-another-name",
              _all(two, lambda d: (d / "out").mkdir()),
              "mesh", "a.json", "b.json", "-o", "./out/.."),
        _case("cli-batch-into-inputs-folder-other-format-is-valid", two,
              "mesh", "a.json", "b.json", "-o", ".", "--format", "msh", "--quiet",
              codes=(0,), outputs=("a.msh", "b.msh")),
        _case("cli-batch-output-is-a-file", _all(two, _precious("out")),
              "mesh", "a.json", "b.json", "-o", "out"),
        _case("cli-batch-duplicate-stems",
              _all(two, lambda d: write_json(d / "sub" / "a.json", SQUARE)),
              "mesh", "a.json", "sub/a.json", "-o", "out"),
        _case("cli-batch-bad-model-refused-before-work", _all(two, _text("p.npz", "nope")),
              "mesh", "a.json", "b.json", "-o", "out", "--model", "p.npz"),
        _case("cli-batch-one-bad-input", _all(two, _json("c.json", BOWTIE)),
              "mesh", "a.json", "c.json", "b.json", "-o", "out", "--quiet",
              codes=(1,), outputs=("out/a.json", "out/b.json"),
              check=_batch_one_error("c.json")),
    ]  # fmt: skip
    return out


def interrupt_cases() -> list[Case]:
    """SIGINT / SIGTERM at the very end of an atomic write (the temporary file complete, not
    yet renamed): no temporary file may be left, and no output."""
    import signal

    out = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        for ext in ("json", "msh"):
            out.append(
                _case(
                    f"signal-{sig.name.lower()}-while-writing-{ext}",
                    _json("d.json", rect_points(5, 3)),
                    "mesh",
                    "d.json",
                    "-o",
                    f"m.{ext}",
                    codes=(130, 128 + sig, -sig),
                    signal_at_rename=int(sig),
                )
            )
    return out


def all_cases() -> list[Case]:
    cases = [
        *domain_json_cases(),
        *geojson_cases(),
        *wkt_cases(),
        *dxf_cases(),
        *cad_cases(),
        *geo_cases(),
        *policy_cases(),
        *mesh_file_cases(),
        *cli_cases(),
        *interrupt_cases(),
    ]
    ids = [c.id for c in cases]
    assert len(ids) == len(set(ids)), "case ids must be unique"
    return cases


# ---------------------------------------------------------------------------------------------
# A fork server for the property tests


def _vm_size() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmSize:"):
            return int(line.split()[1]) * 1024
    return 0


def _warm_up(main: Callable[[list[str]], int], d: Path) -> None:
    """Run each command once in the server, so that its children start with the modules
    imported and numba's kernels loaded (outputs and messages discarded)."""
    write_json(d / "d.json", rect_points(5, 3))
    write_bytes(d / "p.dxf", dxf_bytes())
    write_json(d / "q.json", GOOD_MESH)
    for argv in (
        ["check", "d.json"],
        ["check", "p.dxf", "--size", "1"],
        ["mesh", "d.json", "-o", "m.json"],
        ["quality", "q.json", "--json"],
    ):
        with contextlib.suppress(Exception):
            main([str(d / a) if a.endswith((".json", ".dxf")) else a for a in argv])


def _run_child(
    request: dict, main: Callable[[list[str]], int], streams: list[tuple[str, str]]
) -> None:
    """In a forked child: run ``main(argv)`` as the command line would, then exit."""
    import resource
    import traceback

    code: Any = 98
    try:
        os.setpgid(0, 0)
        os.chdir(request["cwd"])
        for fd, name in ((1, "out"), (2, "err")):
            f = os.open(request[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(f, fd)
            os.close(f)
        (out_enc, out_err), (err_enc, err_err) = streams
        sys.stdout = open(1, "w", encoding=out_enc, errors=out_err, closefd=False)
        sys.stderr = open(2, "w", encoding=err_enc, errors=err_err, closefd=False, buffering=1)
        _, hard = resource.getrlimit(resource.RLIMIT_AS)
        limit = _vm_size() + request["headroom"]
        if hard != resource.RLIM_INFINITY:
            limit = min(limit, hard)
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
        code = main(request["argv"])
    except SystemExit as exc:
        code = exc.code
    except BaseException:
        traceback.print_exc()
    finally:
        with contextlib.suppress(BaseException):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code if isinstance(code, int) else 1)


def serve() -> None:
    """Read one JSON request a line on stdin (``argv``, ``cwd``, ``out``, ``err``, ``timeout``,
    ``headroom``), run ``freemesh.cli.main(argv)`` in a forked child with its output in the
    files ``out`` / ``err`` and its address space limited to ``headroom`` bytes above the
    server's, and answer with one JSON line: ``code`` (negative: killed by that signal),
    ``timed_out``, ``max_rss_kib``, ``seconds``. A crash or a hang of one call cannot take the
    test process with it, and the children start warm."""
    import signal
    import tempfile
    import time

    # The children's streams as Python makes them for the command line (stderr: backslashreplace).
    streams = [(sys.stdout.encoding, sys.stdout.errors), (sys.stderr.encoding, sys.stderr.errors)]
    protocol = os.fdopen(os.dup(1), "w", buffering=1)
    devnull = os.open(os.devnull, os.O_RDWR)
    saved_err = os.dup(2)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    from freemesh.cli import main

    with tempfile.TemporaryDirectory() as d:
        _warm_up(main, Path(d))
    os.dup2(saved_err, 2)
    for line in sys.stdin:
        request = json.loads(line)
        t0 = time.monotonic()
        pid = os.fork()
        if pid == 0:
            _run_child(request, main, streams)
        timed_out = False
        while True:
            done, status, usage = os.wait4(pid, os.WNOHANG)
            if done:
                break
            if time.monotonic() - t0 > request["timeout"]:
                timed_out = True
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(pid, signal.SIGKILL)
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
                done, status, usage = os.wait4(pid, 0)
                break
            time.sleep(0.005)
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, signal.SIGKILL)  # whatever the child left running
        answer = {
            "code": os.waitstatus_to_exitcode(status),
            "timed_out": timed_out,
            "max_rss_kib": usage.ru_maxrss,
            "seconds": time.monotonic() - t0,
        }
        protocol.write(json.dumps(answer) + "\n")
