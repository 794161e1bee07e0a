"""A newcomer's first calls: the note while the kernels compile, the shipped examples, and
`freemesh baseline` at a size by the same rule as `freemesh mesh`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from freemesh.cli import main
from freemesh.geom import kernel_cache
from freemesh.geom.mesh import boundary_node_mask

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOTE = "note: compiling FreeMesh's meshing kernels"


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def marker(tmp_path, monkeypatch) -> Path:
    """A marker that does not exist yet: the kernels count as not compiled."""
    path = tmp_path / "cache" / "freemesh-0123456789abcdef.ready"
    path.parent.mkdir()
    monkeypatch.setattr(kernel_cache, "_marker", lambda: path)
    return path


def test_the_first_mesh_says_the_kernels_compile_and_the_second_does_not(
    tmp_path, capsys, marker
):
    out = tmp_path / "a.json"
    code, _, err = run(["mesh", EXAMPLES / "lplate.json", "--size", "2", "-o", out], capsys)
    assert code == 0, err
    assert err.splitlines()[0].startswith(NOTE)
    assert kernel_cache.USUAL_COMPILE in err.splitlines()[0]
    assert err.count(NOTE) == 1
    assert marker.exists()
    code, _, err = run(["mesh", EXAMPLES / "lplate.json", "--size", "2", "-o", out], capsys)
    assert code == 0 and NOTE not in err


def test_the_note_is_not_written_for_a_failed_meshing(capsys, marker):
    with pytest.raises(RuntimeError), kernel_cache.compile_announced():
        raise RuntimeError("stopped")
    assert NOTE in capsys.readouterr().err
    assert not marker.exists()


def test_bad_input_gets_its_one_error_line_without_the_note(tmp_path, capsys, marker):
    bad = tmp_path / "bad.json"
    bad.write_text("[[0, 0], [1, 1], [1, 0], [0, 1]]")
    code, _, err = run(["mesh", bad, "-o", tmp_path / "o.json"], capsys)
    assert code == 2 and err.count("\n") == 1 and err.startswith("error:")


def test_the_api_says_it_too(marker, capsys):
    import freemesh

    freemesh.mesh(EXAMPLES / "lplate.json", size=2)
    assert NOTE in capsys.readouterr().err
    freemesh.mesh(EXAMPLES / "lplate.json", size=2)
    assert NOTE not in capsys.readouterr().err


@pytest.mark.parametrize(
    ("name", "size"),
    [("plate.step", 4), ("bracket.dxf", 3), ("materials.geojson", 2), ("lplate.json", 2)],
)
def test_every_example_meshes_all_quad_at_about_its_size(tmp_path, capsys, name, size):
    out = tmp_path / "m.json"
    code, _, err = run(["mesh", EXAMPLES / name, "--size", size, "-o", out], capsys)
    assert code == 0, err
    mesh = json.loads(out.read_text())
    quads = np.asarray(mesh["quads"])
    assert len(mesh.get("triangles", [])) == 0
    nodes = np.asarray(mesh["nodes"], dtype=float)
    x, y = nodes[quads, 0], nodes[quads, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y))
    # the quads against area / size^2: a size means what it says
    assert 0.6 <= len(quads) / (area / size**2) <= 1.6, (len(quads), area)


def test_the_lplate_without_a_size_is_told_to_use_one(tmp_path, capsys):
    code, _, err = run(["mesh", EXAMPLES / "lplate.json", "-o", tmp_path / "m.json"], capsys)
    assert code == 0
    assert "--size" in err and err.startswith("warning:")
    code, out, err = run(["check", EXAMPLES / "lplate.json"], capsys)
    assert code == 0 and "ok" in out
    assert err.startswith("warning:") and "e.g. --size " in err


def _boundary_points(path: Path) -> set[tuple[float, float]]:
    mesh = json.loads(path.read_text())
    nodes = np.asarray(mesh["nodes"], dtype=float)
    elements = [np.asarray(mesh["quads"], dtype=np.int64).reshape(-1, 4)]
    if mesh.get("triangles"):
        elements.append(np.asarray(mesh["triangles"], dtype=np.int64).reshape(-1, 3))
    on = boundary_node_mask(len(nodes), *elements)
    return {(round(x, 9), round(y, 9)) for x, y in nodes[on]}


@pytest.mark.parametrize("name", ["lplate.json", "materials.geojson", "bracket.dxf"])
def test_baseline_at_a_size_meshes_the_boundary_freemesh_meshes(tmp_path, capsys, name):
    ours, gmsh = tmp_path / "ours.json", tmp_path / "gmsh.json"
    geometry = EXAMPLES / name
    assert run(["mesh", geometry, "--size", "3", "-o", ours], capsys)[0] == 0
    code, _, err = run(
        ["baseline", geometry, "--size", "3", "--method", "delquad", "-o", gmsh], capsys
    )
    assert code == 0, err
    assert _boundary_points(gmsh) == _boundary_points(ours)


def test_baseline_fullquad_at_a_size_is_all_quad_and_keeps_the_regions(tmp_path, capsys):
    out = tmp_path / "full.json"
    code, _, err = run(
        ["baseline", EXAMPLES / "materials.geojson", "--size", "2", "--method", "fullquad",
         "-o", out], capsys)  # fmt: skip
    assert code == 0, err
    mesh = json.loads(out.read_text())
    assert len(mesh["quads"]) > 0 and not mesh.get("triangles")
    assert sorted(set(mesh["quad_region"])) == [0, 1]
    assert mesh["meta"]["regions"] == ["steel", "rubber"]
