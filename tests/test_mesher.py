"""The mesher: complete all-quad meshes of strictly convex quads, or a clear error."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from shapes import grid_rectangle, square_with_hole

from freemesh.assess.metrics import mesh_quality
from freemesh.extraction.mesher import MesherConfig, MeshingError, mesh_domain
from freemesh.extraction.policy import GeometricPolicy, MLPPolicy
from freemesh.extraction.rules import Rule
from freemesh.geom import planar
from freemesh.geom.domain import parse_domain
from freemesh.geom.quality import element_quality
from freemesh.io.domain_files import load_domain

DOMAINS = Path(__file__).resolve().parents[1] / "domains"


def check_mesh(mesh, domain):
    q = mesh.quad_points()
    assert len(mesh.triangles) == 0
    assert (planar.polygon_areas(q) > 0).all()
    e = np.roll(q, -1, axis=1) - q
    assert (planar.cross2(np.roll(e, 1, axis=1), e) > 0).all(), "a quad is not strictly convex"
    assert mesh.area() == pytest.approx(domain.area, rel=1e-9)
    kept = {tuple(p) for p in mesh.nodes.tolist()}
    assert all(tuple(p) in kept for p in domain.boundary_points.tolist())
    # every quad edge is shared by two quads, or lies on the boundary
    assert mesh_quality(mesh)["non_convex_quads"] == 0


@pytest.mark.parametrize(
    "name", ["pentagon", "bracket", "bottleneck", "wedge", "uneven", "plate_hole"]
)
def test_project_domains_with_the_reference_policy(name):
    domain = load_domain(DOMAINS / f"{name}.json")
    mesh = mesh_domain(domain, GeometricPolicy(), MesherConfig(choose="best"))
    check_mesh(mesh, domain)
    assert mesh.meta["method"] == "freemesh" and mesh.meta["seconds"] > 0


def test_deterministic():
    domain = load_domain(DOMAINS / "bracket.json")
    a = mesh_domain(domain, GeometricPolicy())
    b = mesh_domain(domain, GeometricPolicy())
    np.testing.assert_array_equal(a.nodes, b.nodes)
    np.testing.assert_array_equal(a.quads, b.quads)


def test_a_rectangle_grid_is_meshed_by_squares():
    domain = parse_domain(grid_rectangle(6, 4).tolist())
    mesh = mesh_domain(domain, GeometricPolicy())
    check_mesh(mesh, domain)
    assert len(mesh.quads) == 24
    np.testing.assert_allclose(element_quality(mesh.quad_points()), 1.0)


def test_holes_are_meshed_natively():
    outer, hole = square_with_hole(8, 0.25)
    domain = parse_domain({"outer": outer.tolist(), "holes": [hole.tolist()]})
    mesh = mesh_domain(domain, GeometricPolicy())
    check_mesh(mesh, domain)


class Nonsense:
    """A policy whose every prediction is useless: the fallbacks must still finish."""

    def rule_ranking(self, state):
        return [Rule.CLOSE_LEFT, Rule.CLOSE_RIGHT, Rule.ADD_TWO, Rule.ADD_VERTEX], np.array(
            [-1.0, -1.0]
        )


def test_fallbacks_finish_with_a_useless_policy():
    domain = load_domain(DOMAINS / "pentagon.json")
    mesh = mesh_domain(domain, Nonsense())
    check_mesh(mesh, domain)
    assert mesh.meta["first_choice"] < mesh.meta["steps"]


def test_out_of_work_the_mesher_quadrangulates_what_is_left():
    """The work bound spent (five steps here), every loop left closes by quadrangulation: the
    mesh is finished, valid and exact; the plain mesher, which has no such closure, stops with
    one line instead."""
    domain = load_domain(DOMAINS / "plate_hole.json")
    short = MesherConfig(steps_per_quad=0, max_steps_extra=5)
    mesh = mesh_domain(domain, GeometricPolicy(), short)
    check_mesh(mesh, domain)
    assert mesh.meta["steps"] <= 7 and mesh.meta["quadrangulated"] >= 1
    with pytest.raises(MeshingError, match="gave up after") as info:
        mesh_domain(domain, GeometricPolicy(), replace(short, fallback="plain"))
    assert "\n" not in str(info.value) and len(info.value.partial.quads) > 0


def test_smoothing_never_makes_a_quad_invalid_and_keeps_the_boundary():
    domain = load_domain(DOMAINS / "wedge.json")
    raw = mesh_domain(domain, GeometricPolicy(), MesherConfig(smoothing="none"))
    smooth = mesh_domain(domain, GeometricPolicy(), MesherConfig(smoothing_iterations=200))
    check_mesh(smooth, domain)
    n = len(domain.boundary_points)
    np.testing.assert_array_equal(raw.nodes[:n], smooth.nodes[:n])
    assert (
        element_quality(smooth.quad_points()).min()
        >= element_quality(raw.quad_points()).min() - 1e-9
    )


def test_a_trained_policy_file_meshes(tmp_path):
    from test_experience import grid_mesh

    from freemesh.learn.experience import ExtractionConfig, extract_samples
    from freemesh.learn.fnn import FNNConfig, train_fnn

    nodes, quads = grid_mesh(5, 5)
    samples = extract_samples(nodes, quads, ExtractionConfig(min_elements=5, second_ring_draws=1))
    policy, _ = train_fnn(samples, FNNConfig(hidden=(32, 16), max_epochs=30, threads=1))
    policy.save(tmp_path / "p.npz")
    domain = parse_domain(json.loads((DOMAINS / "pentagon.json").read_text()))
    mesh = mesh_domain(domain, MLPPolicy.load(tmp_path / "p.npz"))
    check_mesh(mesh, domain)


@pytest.mark.parametrize("name", ["two_holes", "annulus", "bracket", "comb", "gear"])
@pytest.mark.parametrize("steps", [0, 40])
def test_out_of_work_any_domain_finishes_holes_and_all(name, steps):
    """A loop that still walks its cut lines is split by a chord to the hole, then closed."""
    domain = load_domain(DOMAINS / f"{name}.json")
    mesh = mesh_domain(
        domain, GeometricPolicy(), MesherConfig(steps_per_quad=0, max_steps_extra=steps)
    )
    check_mesh(mesh, domain)
    assert mesh.meta["quadrangulated"] >= 1


@pytest.mark.parametrize("kind", ["holes", "walk", "spikes", "neck", "uneven", "star"])
@pytest.mark.parametrize("seed", [1, 2])
def test_random_domains_finish_on_the_first_pass(kind, seed):
    from freemesh.extraction.policy import load_shipped_policy
    from freemesh.geom.generate import random_domain

    domain = parse_domain(random_domain(kind, seed))
    mesh = mesh_domain(domain, load_shipped_policy(), MesherConfig())
    check_mesh(mesh, domain)


@pytest.mark.parametrize(
    "kind, seed, why",
    [
        ("spikes", 189, "a 1.3 degree spike, sharper than the quads' least corner (2 degrees)"),
        ("star", 138, "a quad below the sine floor that plain smoothing used to turn inside out"),
    ],
)
def test_stress_polygons_that_once_failed_are_meshed_validly(kind, seed, why):
    from freemesh.extraction.attempts import mesh_until_done
    from freemesh.extraction.policy import load_shipped_policy
    from freemesh.geom.generate import random_domain

    domain = parse_domain(random_domain(kind, seed))
    mesh = mesh_until_done(domain, load_shipped_policy(), MesherConfig())
    check_mesh(mesh, domain)
    assert mesh_quality(mesh)["non_convex_quads"] == 0, why
    assert mesh.meta["attempt"] == 1, why


@pytest.mark.parametrize(
    "name, valence_weight",
    # With the valence factor, domains without holes: a bridged loop visits a node twice, and
    # which visit a connection snapped to (its angle) is the kernel's to know.
    [
        ("bracket", 0.0),
        ("plate_hole", 0.0),
        ("uneven", 0.0),
        ("uneven", 0.2),
        ("wedge", 0.2),
        ("bottleneck", 0.2),
    ],
)
def test_branch_and_bound_picks_what_testing_every_candidate_picks(
    name, valence_weight, monkeypatch
):
    """``choose: best`` tests candidates in order of their bound and stops when none can beat
    the best score found: at every step its winner scores what the best of testing every
    candidate and scoring each by reward x size factor x front size factor x valence factor
    scores (the mesher's defaults: all three factors on; a tie between
    the same quad made by two rules may go either way)."""
    from freemesh.extraction import candidate_kernels, mesher
    from freemesh.extraction.policy import load_shipped_policy

    # The Python step loop, whose calls of the candidate kernel can be watched.
    monkeypatch.setattr(mesher, "STEP_LOOP", "python")
    domain = load_domain(DOMAINS / f"{name}.json")
    policy = load_shipped_policy()
    cfg = MesherConfig(choose="best", valence_weight=valence_weight)
    bounded = mesh_domain(domain, policy, cfg)
    every = candidate_kernels.vertex_candidates

    def valence(a, c):
        """The valence factor of candidate ``c`` from its rule and other corners."""
        pts, ids, angles, i, quads, info = a[1], a[2], a[3], a[4], a[12], a[13]
        n = len(pts)
        before, after = candidate_kernels._CHAIN[info[c, 0]]
        length = before + after + 1
        pos = [(i - before + j) % n for j in range(length)]
        pos += [int(np.flatnonzero(ids == o)[0]) if o >= 0 else -1 for o in info[c, 1 : 5 - length]]
        corner_ids = np.array([ids[p] if p >= 0 else -1 for p in pos], dtype=np.int64)
        return candidate_kernels.valence_factor(
            quads[c], corner_ids, np.array(pos, dtype=np.int64), length, angles, *a[18:21]
        )

    steps = []

    def test_every_one(*a):
        floor, quads, info, rewards, best_only, target, weight = a[10], *a[12:15], *a[15:18]
        if not best_only:
            return every(*a)
        count = every(*a[:10], np.inf, *a[11:15], False, *a[16:])
        chain = candidate_kernels._CHAIN.sum(axis=1) + 1
        score = [
            rewards[c]
            * candidate_kernels.size_factor(quads[c], target, weight)
            * candidate_kernels.new_edge_size_factor(quads[c], chain[info[c, 0]], target, a[21])
            * (valence(a, c) if a[20] else 1.0)
            if info[c, 3] == 0 and rewards[c] >= floor
            else -1.0
            for c in range(count)
        ]
        count = every(*a)  # the kernel's own result is the one cut
        won = np.flatnonzero(info[:count, 3] == 0)
        steps.append((max(score), score[won[0]] if len(won) else -1.0))
        return count

    monkeypatch.setattr(candidate_kernels, "vertex_candidates", test_every_one)
    full = mesh_domain(domain, policy, cfg)
    np.testing.assert_array_equal(bounded.quads, full.quads)
    best, chosen = np.array(steps).T
    assert len(steps) > 20
    np.testing.assert_allclose(chosen, best, rtol=1e-12, atol=0)
