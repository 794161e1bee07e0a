"""Gmsh Blossom / DelQuad baselines: boundary kept bit for bit, CCW, deterministic, golden."""

from __future__ import annotations

import threading
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from freemesh.assess.baselines import BaselineError, gmsh_quad_mesh, load_as_given
from freemesh.geom.domain import Domain, parse_domain
from freemesh.geom.planar import polygon_areas

METHODS = ("blossom", "delquad")

PAPER_DOMAINS = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "paper_domains"


def _rectangle(x0: float, y0: float, w: int, h: int, per_unit: int = 2) -> list[list[float]]:
    """Counter-clockwise ring of a w x h rectangle with ``per_unit`` boundary points per unit."""
    k = per_unit
    bottom = [[x0 + i / k, y0] for i in range(w * k)]
    right = [[x0 + w, y0 + j / k] for j in range(h * k)]
    top = [[x0 + w - i / k, y0 + h] for i in range(w * k)]
    left = [[x0, y0 + h - j / k] for j in range(h * k)]
    return bottom + right + top + left


def rectangle_domain() -> Domain:
    return parse_domain({"name": "rect4x2", "outer": _rectangle(0.0, 0.0, 4, 2)})


def holed_domain() -> Domain:
    return parse_domain(
        {
            "name": "rect6x4-hole",
            "outer": _rectangle(0.0, 0.0, 6, 4),
            "holes": [_rectangle(2.0, 1.0, 2, 2)],
        }
    )


SMALL = {"rect": rectangle_domain, "hole": holed_domain}


@cache
def _mesh(which: str, method: str):
    return gmsh_quad_mesh(SMALL[which](), method)


def _check_boundary_kept(mesh, domain: Domain) -> None:
    b = domain.boundary_points
    # Bit for bit, not approximately: the baseline must keep the given vertices.
    assert np.array_equal(mesh.nodes[: len(b)], b)
    # ...and no other node lies on the boundary: the first len(b) nodes are all of them.
    assert len(np.unique(mesh.nodes, axis=0)) == len(mesh.nodes)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("which", sorted(SMALL))
def test_small_domains(which: str, method: str) -> None:
    domain = SMALL[which]()
    mesh = _mesh(which, method)
    _check_boundary_kept(mesh, domain)
    assert len(mesh.quads) > 0
    # Every element counter-clockwise with positive area.
    assert (polygon_areas(mesh.quad_points()) > 0).all()
    if len(mesh.triangles):
        assert (polygon_areas(mesh.triangle_points()) > 0).all()
    # The elements tile the domain, hole excluded.
    assert mesh.area() == pytest.approx(domain.area, rel=1e-9)
    # Every node is used by an element.
    used = np.union1d(mesh.quads.ravel(), mesh.triangles.ravel())
    np.testing.assert_array_equal(used, np.arange(len(mesh.nodes)))
    meta = mesh.meta
    assert meta["method"] == f"gmsh-{method}"
    assert meta["domain"] == domain.name
    assert meta["seed"] == 0
    assert meta["warnings"] == []
    assert meta["seconds"] > 0.0
    assert meta["gmsh_version"].count(".") == 2


@pytest.mark.parametrize("method", METHODS)
def test_deterministic(method: str) -> None:
    first = _mesh("hole", method)
    second = gmsh_quad_mesh(holed_domain(), method)
    np.testing.assert_array_equal(first.nodes, second.nodes)
    np.testing.assert_array_equal(first.quads, second.quads)
    np.testing.assert_array_equal(first.triangles, second.triangles)


def test_works_off_the_main_thread() -> None:
    result: dict[str, object] = {}

    def work() -> None:
        try:
            result["mesh"] = gmsh_quad_mesh(rectangle_domain(), "delquad")
        except BaseException as exc:  # report in the main thread
            result["error"] = exc

    t = threading.Thread(target=work)
    t.start()
    t.join(timeout=60)
    assert "error" not in result, result.get("error")
    np.testing.assert_array_equal(result["mesh"].quads, _mesh("rect", "delquad").quads)


def test_warnings_are_carried_into_meta() -> None:
    # Odd boundary (7 edges in total): the loader splits a segment and says so.
    domain = parse_domain([[0, 0], [2, 0], [3, 0], [3, 1], [3, 2], [1, 2], [0, 1]])
    mesh = gmsh_quad_mesh(domain, "blossom")
    assert mesh.meta["warnings"] == list(domain.warnings)
    assert len(domain.warnings) == 1
    _check_boundary_kept(mesh, domain)


def test_unknown_method() -> None:
    with pytest.raises(ValueError, match="blossom"):
        gmsh_quad_mesh(rectangle_domain(), "paving")  # type: ignore[arg-type]


def test_gmsh_failure_is_a_baseline_error() -> None:
    # A collinear "domain" (built directly, bypassing the loader's checks): nothing to mesh.
    flat = Domain(name="flat", outer=np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]))
    with pytest.raises(BaselineError) as info:
        gmsh_quad_mesh(flat, "blossom")
    assert "\n" not in str(info.value)
    # Gmsh was finalised: the next call works.
    assert len(gmsh_quad_mesh(rectangle_domain(), "blossom").quads) > 0


# ---------------------------------------------------------------------------------------------
# Golden numbers on the paper's test domains D1-D10 (Gmsh 4.15.2, seed 0), measured once and
# pinned. A change means Gmsh, the loader or the settings changed; check the metrics against the
# reference runs in ../shared/benchmarks/README.md before updating them.

GOLDEN = {
    # domain: (blossom quads, blossom triangles, delquad quads, delquad triangles), boundary as
    # given (baselines.load_as_given). D8's boundary has an odd edge count, hence its triangles.
    "D1": (1039, 0, 848, 2),
    "D2": (890, 0, 717, 10),
    "D3": (1829, 0, 1431, 0),
    "D4": (329, 0, 261, 0),
    "D5": (522, 0, 413, 0),
    "D6": (979, 0, 826, 2),
    "D7": (718, 0, 566, 4),
    "D8": (1275, 399, 1088, 125),
    "D9": (403, 0, 321, 0),
    "D10": (2918, 0, 2366, 0),
}

GOLDEN_CASES = [
    pytest.param(name, method, counts[2 * k], counts[2 * k + 1], id=f"{name}-{method}")
    for name, counts in GOLDEN.items()
    for k, method in enumerate(METHODS)
]

needs_paper_domains = pytest.mark.skipif(
    not PAPER_DOMAINS.is_dir(),
    reason=f"paper domains not found at {PAPER_DOMAINS} (the shared benchmarks folder)",
)


@needs_paper_domains
@pytest.mark.parametrize("name, method, quads, triangles", GOLDEN_CASES)
def test_paper_domain_golden(name: str, method: str, quads: int, triangles: int) -> None:
    domain = load_as_given(PAPER_DOMAINS / f"{name}.json")
    mesh = gmsh_quad_mesh(domain, method)
    _check_boundary_kept(mesh, domain)
    assert (len(mesh.quads), len(mesh.triangles)) == (quads, triangles)
    assert mesh.area() == pytest.approx(domain.area, rel=1e-9)


# The reference Gmsh rows of shared/benchmarks/README.md (averages over D1-D10).
REFERENCE = {
    "blossom": dict(
        quads=1090,
        triangles=39.9,
        singularity=326,
        element_quality=0.868,
        min_angle_dev=18.2,
        max_angle_dev=20.8,
        scaled_jacobian=0.903,
        stretch=0.787,
        taper=0.182,
    ),
    "delquad": dict(
        quads=884,
        triangles=14.3,
        singularity=99,
        element_quality=0.914,
        min_angle_dev=12.1,
        max_angle_dev=13.4,
        scaled_jacobian=0.946,
        stretch=0.859,
        taper=0.095,
    ),
}


@needs_paper_domains
@pytest.mark.parametrize("method", METHODS)
def test_paper_averages_match_the_reference_gmsh_runs(method: str) -> None:
    from freemesh.assess.metrics import mesh_quality

    rows = [
        mesh_quality(gmsh_quad_mesh(load_as_given(PAPER_DOMAINS / f"D{i}.json"), method))
        for i in range(1, 11)
    ]
    for key, ref in REFERENCE[method].items():
        mean = float(np.mean([r[key] for r in rows]))
        assert mean == pytest.approx(ref, rel=0.02), key


@pytest.mark.parametrize("which", ["rectangle", "holed"])
def test_fullquad_is_all_quad_on_the_boundary_split_in_two(which: str) -> None:
    """Subdivided DelQuad: all quads, CCW, the area exact, the given boundary points still the
    first nodes, and every boundary segment's midpoint a node (the boundary of
    :func:`freemesh.geom.generate.refine` with factor 2)."""
    from freemesh.geom.generate import refine
    from freemesh.geom.mesh import boundary_node_mask

    domain = rectangle_domain() if which == "rectangle" else holed_domain()
    mesh = gmsh_quad_mesh(domain, "fullquad")
    assert len(mesh.triangles) == 0 and len(mesh.quads) > 0
    assert (polygon_areas(mesh.quad_points()) > 0).all()
    assert abs(polygon_areas(mesh.quad_points()).sum() - domain.area) < 1e-9
    n = len(domain.boundary_points)
    assert np.array_equal(mesh.nodes[:n], domain.boundary_points)
    on_boundary = mesh.nodes[boundary_node_mask(len(mesh.nodes), mesh.quads, mesh.triangles)]
    split = refine(domain, 2).boundary_points
    assert len(on_boundary) == len(split)
    nearest = np.linalg.norm(on_boundary[:, None] - split[None], axis=2).min(axis=0)
    assert nearest.max() < 1e-9
