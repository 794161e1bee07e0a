"""Mesh files (.json, .msh, .vtu, .inp) and PNG plots: round trips, atomic writes, bad input."""

from __future__ import annotations

import json
import time
from pathlib import Path

import meshio
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from freemesh.assess.plot import plot_mesh
from freemesh.geom.mesh import Mesh
from freemesh.io import files
from freemesh.io.mesh_files import MeshFormatError, read_mesh, write_mesh

EXTENSIONS = (".json", ".msh", ".vtu", ".inp")


def mixed_mesh() -> Mesh:
    """Two quads and a triangle; the second quad and the triangle are given clockwise.

    Coordinates are not short decimals, so a lossy float format would show.
    """
    rng = np.random.default_rng(7)
    nodes = (
        np.array([[0, 0], [1, 0], [2, 0], [0, 1], [1, 1], [2, 1], [1.5, 2]], dtype=np.float64)
        + rng.uniform(-0.1, 0.1, size=(7, 2)) / 3.0
    )
    quads = [[0, 1, 4, 3], [1, 4, 5, 2]]
    triangles = [[4, 6, 5]]
    meta = {"method": "test", "domain": "mixed", "seed": 3, "warnings": ["w1"], "seconds": 0.25}
    return Mesh(nodes, quads, triangles, meta)


def quad_mesh() -> Mesh:
    """A 3 x 2 grid of quads, all counter-clockwise, no triangles."""
    xs, ys = np.meshgrid(np.linspace(0.0, 3.0, 4), np.linspace(0.0, 2.0, 3))
    nodes = np.column_stack([xs.ravel(), ys.ravel()]) * np.pi
    idx = np.arange(12).reshape(3, 4)
    quads = np.column_stack(
        [idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()]
    )
    return Mesh(nodes, quads, meta={"method": "grid"})


MESHES = {"mixed": mixed_mesh, "quads": quad_mesh}


@pytest.mark.parametrize("ext", EXTENSIONS)
@pytest.mark.parametrize("which", sorted(MESHES))
def test_round_trip(tmp_path: Path, ext: str, which: str) -> None:
    mesh = MESHES[which]()
    path = tmp_path / f"mesh{ext}"
    write_mesh(mesh, path)
    back = read_mesh(path)

    assert back.nodes.shape == mesh.nodes.shape
    np.testing.assert_allclose(back.nodes, mesh.nodes, rtol=0.0, atol=1e-12)
    expected = mesh.oriented()  # reading reorients every element counter-clockwise
    np.testing.assert_array_equal(back.quads, expected.quads)
    np.testing.assert_array_equal(back.triangles, expected.triangles)
    assert back.triangles.shape[1] == 3
    if ext == ".json":
        assert back.meta == mesh.meta
    else:
        assert back.meta == {}


def test_json_layout_has_triangles_even_when_empty(tmp_path: Path) -> None:
    path = tmp_path / "m.json"
    write_mesh(quad_mesh(), path)
    data = json.loads(path.read_text())
    assert set(data) == {"nodes", "quads", "triangles", "meta"}
    assert data["triangles"] == []
    assert data["quads"][0] == [0, 1, 5, 4]


def test_json_meta_accepts_numpy_values(tmp_path: Path) -> None:
    mesh = quad_mesh().with_meta(seconds=np.float64(0.5), seed=np.int64(4), shape=np.arange(2))
    path = tmp_path / "m.json"
    write_mesh(mesh, path)
    assert read_mesh(path).meta == {"method": "grid", "seconds": 0.5, "seed": 4, "shape": [0, 1]}


def test_inp_uses_plane_element_names(tmp_path: Path) -> None:
    path = tmp_path / "m.inp"
    write_mesh(mixed_mesh(), path)
    text = path.read_text()
    assert "*ELEMENT, TYPE=CPS4" in text
    assert "*ELEMENT, TYPE=CPS3" in text
    assert "CAX4P" not in text
    assert "R3D3" not in text


def test_msh_is_gmsh22_ascii(tmp_path: Path) -> None:
    path = tmp_path / "m.msh"
    write_mesh(mixed_mesh(), path)
    assert path.read_text().splitlines()[:2] == ["$MeshFormat", "2.2 0 8"]


def test_msh_written_by_gmsh_itself_reads(tmp_path: Path) -> None:
    # Gmsh's own output: format 4.1, with point and line elements besides the quads.
    gmsh = pytest.importorskip("gmsh")
    path = tmp_path / "square.msh"
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.addRectangle(0, 0, 0, 2, 1)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.RecombineAll", 1)
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.25)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        gmsh.model.mesh.generate(2)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    assert path.read_text().splitlines()[1].startswith("4.1")
    back = read_mesh(path)
    assert len(back.quads) > 0
    assert back.area() == pytest.approx(2.0, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# Atomic writes


def _only(tmp_path: Path) -> list[str]:
    return sorted(p.name for p in tmp_path.iterdir())


def test_failing_json_write_leaves_existing_file(tmp_path: Path) -> None:
    path = tmp_path / "m.json"
    path.write_text("previous content")
    bad = quad_mesh().with_meta(handle=object())  # not JSON-serialisable
    with pytest.raises(MeshFormatError, match="JSON"):
        write_mesh(bad, path)
    assert path.read_text() == "previous content"
    assert _only(tmp_path) == ["m.json"]


@pytest.mark.parametrize("ext", [".msh", ".vtu", ".inp"])
def test_failing_meshio_write_leaves_existing_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, ext: str
) -> None:
    path = tmp_path / f"m{ext}"
    path.write_text("previous content")

    def half_write(filename, *args, **kwargs):
        Path(filename).write_text("partial")
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(meshio, "write", half_write)
    with pytest.raises(MeshFormatError, match="disk on fire"):
        write_mesh(mixed_mesh(), path)
    assert path.read_text() == "previous content"
    assert _only(tmp_path) == [f"m{ext}"]


def test_failing_rename_leaves_no_temp_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "m.vtu"

    def refuse(src, dst):
        raise PermissionError("read-only")

    monkeypatch.setattr(files.os, "replace", refuse)
    with pytest.raises(PermissionError):
        write_mesh(quad_mesh(), path)
    assert _only(tmp_path) == []


def test_successful_write_replaces_and_leaves_no_temp(tmp_path: Path) -> None:
    path = tmp_path / "m.msh"
    path.write_text("old")
    write_mesh(mixed_mesh(), path)
    assert path.read_text().startswith("$MeshFormat")
    assert _only(tmp_path) == ["m.msh"]


# ---------------------------------------------------------------------------------------------
# Bad input


@pytest.mark.parametrize("name", ["m.stl", "m", "m.json.bak"])
def test_unknown_extension(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    with pytest.raises(MeshFormatError) as info:
        write_mesh(quad_mesh(), path)
    msg = str(info.value)
    assert "\n" not in msg
    assert all(ext in msg for ext in EXTENSIONS)
    assert not path.exists()
    path.write_text("{}")
    with pytest.raises(MeshFormatError, match="unknown mesh format"):
        read_mesh(path)


@pytest.mark.parametrize("ext", EXTENSIONS)
def test_missing_file(tmp_path: Path, ext: str) -> None:
    with pytest.raises(MeshFormatError, match="does not exist"):
        read_mesh(tmp_path / f"nope{ext}")


@pytest.mark.parametrize("ext", EXTENSIONS)
@pytest.mark.parametrize("content", ["", "garbage\n1 2 3\n", "TRUNCATE"])
def test_corrupt_file(tmp_path: Path, ext: str, content: str, capfd) -> None:
    path = tmp_path / f"bad{ext}"
    if content == "TRUNCATE":
        write_mesh(mixed_mesh(), path)
        text = path.read_bytes()
        path.write_bytes(text[: len(text) // 2])
    else:
        path.write_text(content)
    with pytest.raises(MeshFormatError) as info:
        read_mesh(path)
    assert "\n" not in str(info.value)
    assert capfd.readouterr().err == ""  # meshio's console warnings are not shown


@pytest.mark.parametrize(
    "data, match",
    [
        ([1, 2], "not a mesh object"),
        ({"quads": []}, "no 'nodes'"),
        ({"nodes": [[0, 0]], "quads": [[0, 0, 0]]}, "'quads' must be"),
        ({"nodes": [[0, 0], [1, 0], [1, 1]], "quads": [], "triangles": [[0, 1, 3]]}, "node 3"),
        ({"nodes": [[0, "x"]], "quads": []}, "'nodes' must be"),
        ({"nodes": [], "quads": [], "meta": []}, "'meta' must be"),
    ],
)
def test_invalid_json_mesh(tmp_path: Path, data, match: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(MeshFormatError, match=match):
        read_mesh(path)


# ---------------------------------------------------------------------------------------------
# Plots


def test_plot_writes_png(tmp_path: Path) -> None:
    path = tmp_path / "m.png"
    plot_mesh(mixed_mesh(), path)
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 1000
    assert _only(tmp_path) == ["m.png"]


def test_plot_large_mesh_quickly(tmp_path: Path) -> None:
    n = 100
    xs, ys = np.meshgrid(np.linspace(0.0, 4.0, n + 1), np.linspace(0.0, 2.0, n + 1))
    nodes = np.column_stack([(xs + 0.02 * np.sin(5 * ys)).ravel(), ys.ravel()])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = np.column_stack(
        [idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()]
    )
    mesh = Mesh(nodes, quads[100:], quads[:100, :3], {"method": "grid", "domain": "strip"})
    path = tmp_path / "big.png"
    start = time.perf_counter()
    plot_mesh(mesh, path, title="10,000 elements")
    assert time.perf_counter() - start < 10.0  # about 0.3 s here; generous for slow CI
    assert path.stat().st_size > 1000


HOSTILE_NAMES = [
    'a"\n$EndPhysicalNames\nevil',
    "100% steel",
    "back\\slash",
    "tab\there",
    "\x1b[2J",
    "acier trempé",
    "a b",
    "a_b",
    "R1a",
    "1a",
    "x" * 200,
]


def region_mesh(names: list[str]) -> Mesh:
    """A strip of one quad per region, named by ``names``."""
    k = len(names)
    xs = np.arange(k + 1, dtype=np.float64)
    nodes = np.concatenate([np.c_[xs, np.zeros(k + 1)], np.c_[xs, np.ones(k + 1)]])
    quads = [[i, i + 1, k + 2 + i, k + 1 + i] for i in range(k)]
    return Mesh(nodes, quads, [], {"regions": list(names)}, quad_region=np.arange(k))


def test_msh_region_names_round_trip_and_inject_nothing(tmp_path: Path) -> None:
    p = tmp_path / "r.msh"
    write_mesh(region_mesh(HOSTILE_NAMES), p)
    lines = p.read_text(encoding="utf-8").splitlines()
    block = lines[lines.index("$PhysicalNames") : lines.index("$EndPhysicalNames") + 1]
    assert len(block) == len(HOSTILE_NAMES) + 3  # header, count, one line a name, end
    assert all(line.count('"') == 2 for line in block[2:-1])
    assert read_mesh(p).meta["regions"] == HOSTILE_NAMES


def test_inp_set_names_are_distinct_and_plain(tmp_path: Path) -> None:
    from freemesh.io.mesh_files import inp_set_name

    names = [inp_set_name(n) for n in HOSTILE_NAMES]
    assert len(set(names)) == len(names)
    assert all(n[0].isalpha() and n.isascii() and len(n) <= 80 for n in names)
    assert all(c.isalnum() or c == "_" for n in names for c in n)
    assert inp_set_name("steel") == "steel"
    p = tmp_path / "r.inp"
    write_mesh(region_mesh(HOSTILE_NAMES), p)
    text = p.read_text()
    assert all(f"*ELSET, ELSET={n}" in text or f"ELSET={n}" in text for n in names)


@settings(max_examples=200)
@given(st.text(min_size=1, max_size=30), st.text(min_size=1, max_size=30))
def test_inp_set_names_never_collide(a: str, b: str) -> None:
    from freemesh.io.mesh_files import inp_set_name, msh_name, msh_name_decoded

    assert (inp_set_name(a) == inp_set_name(b)) == (a == b)
    assert msh_name_decoded(msh_name(a)) == a


def test_a_huge_node_index_is_a_format_error(tmp_path: Path) -> None:
    p = tmp_path / "m.json"
    big = 10**23
    p.write_text(f'{{"nodes": [[0,0],[1,0],[1,1],[0,1]], "quads": [[0,1,2,{big}]]}}')
    with pytest.raises(MeshFormatError, match="'quads' must be a list of rows of 4 integers"):
        read_mesh(p)


def test_an_interrupted_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    target = tmp_path / "m.vtu"

    def interrupted(tmp: Path) -> None:
        tmp.write_bytes(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        files.atomic_write(target, interrupted)
    assert list(tmp_path.iterdir()) == []


def test_same_file_sees_links(tmp_path: Path) -> None:
    a = tmp_path / "a.json"
    a.write_text("{}")
    (tmp_path / "link.json").symlink_to(a)
    (tmp_path / "hard.json").hardlink_to(a)
    assert files.same_file(tmp_path / "link.json", a)
    assert files.same_file(tmp_path / "hard.json", a)
    assert files.same_file(tmp_path / "sub" / ".." / "a.json", a)
    assert not files.same_file(tmp_path / "b.json", a)
    assert files.check_writable(tmp_path) is None
    assert files.check_writable(tmp_path / "missing") is not None
