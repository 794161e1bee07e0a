"""The command line: outputs, and the bad-input contract (exit 2, one error line, no file)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from shapes import grid_rectangle

from freemesh.cli import main

BAD_DOMAINS = {
    "missing": None,
    "not_json": "[[0, 0], [1, 0],",
    "not_a_polygon": '{"outer": "square"}',
    "scalar": "3.5",
    "too_few_points": "[[0, 0], [1, 0], [0, 1]]",
    "non_finite": "[[0, 0], [1, 0], [1, NaN], [0, 1]]",
    "not_numbers": '[[0, 0], [1, 0], [1, "1"], [0, 1]]',
    "self_intersecting": "[[0, 0], [1, 1], [1, 0], [0, 1]]",
    "zero_area": "[[0, 0], [1, 0], [2, 0], [3, 0]]",
    "hole_outside": '{"outer": [[0,0],[1,0],[1,1],[0,1]], "holes": [[[2,2],[3,2],[3,3],[2,3]]]}',
    "hole_crossing": '{"outer": [[0,0],[4,0],[4,4],[0,4]], "holes": [[[3,1],[5,1],[5,2],[3,2]]]}',
    "holes_overlapping": '{"outer": [[0,0],[9,0],[9,9],[0,9]], "holes": '
    "[[[1,1],[5,1],[5,5],[1,5]], [[2,2],[6,2],[6,6],[2,6]]]}",
    "unknown_key": '{"outer": [[0,0],[1,0],[1,1],[0,1]], "hole": []}',
    "empty": "",
    "directory": "DIR",
}


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def bad_domain(tmp_path, kind):
    content = BAD_DOMAINS[kind]
    if content is None:
        return tmp_path / "does_not_exist.json"
    if content == "DIR":
        (tmp_path / "adir").mkdir()
        return tmp_path / "adir"
    p = tmp_path / f"{kind}.json"
    p.write_text(content)
    return p


@pytest.mark.parametrize("kind", sorted(BAD_DOMAINS))
@pytest.mark.parametrize("command", ["check", "baseline"])
def test_bad_domains_are_refused(tmp_path, capsys, command, kind):
    domain = bad_domain(tmp_path, kind)
    out_new = tmp_path / "new.json"
    out_old = tmp_path / "old.json"
    out_old.write_text("precious")
    argv = [command, domain]
    for target in (out_new, out_old):
        args = argv + (["--method", "delquad", "-o", target] if command == "baseline" else [])
        code, out, err = run(args, capsys)
        assert code == 2
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: "), err
        assert "Traceback" not in err and out == ""
    assert not out_new.exists()
    assert out_old.read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".json") == sorted(
        {"old.json", domain.name} - {"does_not_exist.json", "adir"}
    )


def test_check_and_baseline_and_quality_and_plot(tmp_path, capsys):
    dom = tmp_path / "rect.json"
    dom.write_text(json.dumps({"name": "rect", "outer": grid_rectangle(6, 3).tolist()}))
    code, out, err = run(["check", dom], capsys)
    assert code == 0 and "domain 'rect': ok" in out and err == ""
    mesh_path = tmp_path / "rect.msh"
    code, out, err = run(["baseline", dom, "--method", "blossom", "-o", mesh_path], capsys)
    assert code == 0 and mesh_path.exists()
    json_path = tmp_path / "rect_mesh.json"
    assert run(["baseline", dom, "--method", "delquad", "-o", json_path], capsys)[0] == 0
    meta = json.loads(json_path.read_text())["meta"]
    assert meta["method"] == "gmsh-delquad" and meta["domain"] == "rect" and "seconds" in meta
    code, out, err = run(["quality", json_path, "--json"], capsys)
    q = json.loads(out)
    assert list(q) == [
        "quads",
        "triangles",
        "singularity",
        "element_quality",
        "min_angle_dev",
        "max_angle_dev",
        "scaled_jacobian",
        "stretch",
        "taper",
        "non_convex_quads",
        "min_scaled_jacobian",
    ]
    assert q["quads"] > 0 and q["non_convex_quads"] == 0
    png = tmp_path / "rect.png"
    assert run(["plot", json_path, "-o", png], capsys)[0] == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_warnings_are_one_line_each(tmp_path, capsys):
    dom = tmp_path / "odd.json"
    dom.write_text("[[0, 0], [2, 0], [2, 1], [1, 1.5], [0, 1]]")
    code, out, err = run(["check", dom], capsys)
    assert code == 0
    assert [line.split(":")[0] for line in err.splitlines()] == ["warning"]
    code, out, err = run(["check", dom, "--odd-boundary", "error"], capsys)
    assert code == 2 and err.startswith("error: ") and "odd" in err


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["frobnicate"],
        ["baseline", "X.json", "--method", "paving", "-o", "o.json"],
        ["quality"],
    ],
)
def test_usage_errors_are_one_line(capsys, argv):
    code, out, err = run(argv, capsys)
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("error: ")


def test_bad_outputs_are_refused_before_work(tmp_path, capsys):
    dom = tmp_path / "rect.json"
    dom.write_text(json.dumps(grid_rectangle(4, 2).tolist()))
    for target in (tmp_path / "m.stl", tmp_path / "nodir" / "m.json", tmp_path):
        code, _, err = run(["baseline", dom, "--method", "delquad", "-o", target], capsys)
        assert code == 2 and err.startswith("error: cannot write")
    bad_mesh = tmp_path / "bad.json"
    bad_mesh.write_text('{"nodes": [[0, 0]], "quads": [[0, 1, 2, 3]], "triangles": []}')
    for argv in (["quality", bad_mesh], ["plot", bad_mesh, "-o", tmp_path / "p.png"]):
        code, _, err = run(argv, capsys)
        assert code == 2 and len(err.splitlines()) == 1 and err.startswith("error: ")
    assert not (tmp_path / "p.png").exists()


def test_console_script_runs(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "freemesh.cli", "check", str(tmp_path / "none.json")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().startswith("error: domain file")


@pytest.fixture(scope="module")
def small_policy(tmp_path_factory):
    from test_experience import grid_mesh

    from freemesh.learn.experience import ExtractionConfig, extract_samples
    from freemesh.learn.fnn import FNNConfig, train_fnn

    nodes, quads = grid_mesh(5, 5)
    samples = extract_samples(nodes, quads, ExtractionConfig(min_elements=5, second_ring_draws=0))
    policy, _ = train_fnn(samples, FNNConfig(hidden=(16,), max_epochs=10, threads=1))
    path = tmp_path_factory.mktemp("policy") / "p.npz"
    policy.save(path)
    return path


@pytest.mark.parametrize("kind", sorted(BAD_DOMAINS))
def test_mesh_refuses_bad_domains(tmp_path, capsys, small_policy, kind):
    domain = bad_domain(tmp_path, kind)
    out = tmp_path / "out.msh"
    code, _, err = run(["mesh", domain, "-o", out, "--model", small_policy], capsys)
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("error: ")
    assert not out.exists()


def test_mesh_writes_an_all_quad_mesh_with_timing(tmp_path, capsys, small_policy):
    dom = tmp_path / "rect.json"
    dom.write_text(json.dumps({"name": "rect", "outer": grid_rectangle(6, 3).tolist()}))
    out = tmp_path / "mesh.json"
    code, _, err = run(["mesh", dom, "-o", out, "--model", small_policy, "--seed", "3"], capsys)
    assert code == 0, err
    data = json.loads(out.read_text())
    assert data["triangles"] == [] and len(data["quads"]) > 0
    from freemesh.io.mesh_files import read_mesh

    assert read_mesh(out).area() == pytest.approx(18.0)
    assert data["meta"]["method"] == "freemesh" and data["meta"]["seed"] == 3
    assert data["meta"]["seconds"] > 0
    for ext in (".msh", ".vtu", ".inp"):
        assert (
            run(["mesh", dom, "-o", tmp_path / f"m{ext}", "--model", small_policy], capsys)[0] == 0
        )


def test_mesh_cleans_up_unless_told_not_to(tmp_path, capsys):
    dom = tmp_path / "uneven.json"
    dom.write_text((Path(__file__).resolve().parents[1] / "domains" / "uneven.json").read_text())
    meta = {}
    for flag in ([], ["--no-cleanup"]):
        out = tmp_path / f"m{len(flag)}.json"
        code, _, err = run(["mesh", dom, "-o", out, *flag], capsys)  # the shipped policy
        assert code == 0, err
        meta[bool(flag)] = json.loads(out.read_text())["meta"]
    assert "cleanup" not in meta[True]
    c = meta[False]["cleanup"]
    assert c["cost_after"] < c["cost_before"] and c["collapses"] + c["rotations"] > 0


def test_mesh_refuses_odd_boundary_on_request_and_a_bad_model(tmp_path, capsys, small_policy):
    dom = tmp_path / "odd.json"
    dom.write_text("[[0, 0], [2, 0], [2, 1], [1, 1.5], [0, 1]]")
    code, _, err = run(
        [
            "mesh",
            dom,
            "-o",
            tmp_path / "m.json",
            "--odd-boundary",
            "error",
            "--model",
            small_policy,
        ],
        capsys,
    )
    assert code == 2 and "odd" in err
    bad = tmp_path / "bad.npz"
    bad.write_text("nope")
    code, _, err = run(["mesh", dom, "-o", tmp_path / "m.json", "--model", bad], capsys)
    assert code == 2 and err.startswith("error: ") and len(err.splitlines()) == 1
    assert not (tmp_path / "m.json").exists()


def _broken_quality(monkeypatch, exc: Exception) -> None:
    import freemesh.assess.metrics

    def broken(mesh):
        raise exc

    monkeypatch.setattr(freemesh.assess.metrics, "mesh_quality", broken)


def test_a_meshing_failure_is_one_line_and_exit_1(tmp_path, capsys, monkeypatch):
    from freemesh.errors import MeshingError

    path = tmp_path / "m.json"
    assert (
        run(["baseline", str(_rect(tmp_path)), "--method", "delquad", "-o", str(path)], capsys)[0]
        == 0
    )
    _broken_quality(monkeypatch, MeshingError("stuck at the end"))
    code, _, err = run(["quality", str(path)], capsys)
    assert code == 1 and err.strip().splitlines() == ["error: meshing failed: stuck at the end"]


def test_a_bug_is_one_line_or_with_freemesh_debug_a_traceback(tmp_path, capsys, monkeypatch):
    path = tmp_path / "m.json"
    assert (
        run(["baseline", str(_rect(tmp_path)), "--method", "delquad", "-o", str(path)], capsys)[0]
        == 0
    )
    _broken_quality(monkeypatch, ZeroDivisionError("oops\nsecond line"))
    code, _, err = run(["quality", str(path)], capsys)
    assert code == 1 and err.strip().splitlines() == [
        "error: internal error: ZeroDivisionError: oops second line"
    ]
    monkeypatch.setenv("FREEMESH_DEBUG", "1")
    code, _, err = run(["quality", str(path)], capsys)
    assert code == 1 and "Traceback (most recent call last)" in err
    last = err.strip().splitlines()[-1]
    assert last == "error: internal error: ZeroDivisionError: oops second line"


def _rect(tmp_path) -> Path:
    path = tmp_path / "rect.json"
    path.write_text(json.dumps(grid_rectangle(4, 2).tolist()))
    return path
