"""Expert iteration: the search's kept choices, recorded while meshing, are samples whose target
is the cut the search made, in the frame the policy reads its point in."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from shapes import grid_rectangle
from test_evolve import FNN
from test_properties import star_polygons, walk_polygons

from freemesh.errors import MeshingError
from freemesh.extraction.mesher import MesherConfig, mesh_domain
from freemesh.extraction.policy import load_shipped_policy
from freemesh.extraction.rules import Rule
from freemesh.geom.domain import parse_domain
from freemesh.geom.quality import quad_quality
from freemesh.io.domain_files import load_domain
from freemesh.learn.evolve import EvolveConfig, evolve_round
from freemesh.learn.experience import COLUMNS, ExtractionConfig
from freemesh.learn.expert import choice_samples

DOMAINS = Path(__file__).resolve().parents[1] / "domains"


@pytest.fixture(scope="module")
def recorded():
    """The kite meshed with eq. 13's unit (no size pull): state and point in one frame."""
    cfg = MesherConfig(size_pull=0.0, cleanup=False)
    domain = load_domain(DOMAINS / "val_kite.json")
    choices: list = []
    mesh = mesh_domain(domain, load_shipped_policy(), cfg, choices=choices)
    return mesh, choices, mesh_domain(domain, load_shipped_policy(), cfg)


def test_recording_does_not_change_the_mesh(recorded):
    mesh, choices, plain = recorded
    np.testing.assert_array_equal(mesh.quads, plain.quads)
    np.testing.assert_array_equal(mesh.nodes, plain.nodes)
    # one choice per element the search cut, in the order the front kept them
    elements = [c.element for c in choices]
    assert elements == sorted(set(elements)) and 0.8 * len(mesh.quads) <= len(choices)
    assert len(choices) <= len(mesh.quads)


def test_the_target_is_the_cut_in_the_policy_frame(recorded):
    """S_t lists P_l2, P_l1, P_0, P_r1, P_r2 in eq. 13's frame (P_0 at 0, P_r1 at (1, 0)): the
    rule's quad rebuilt from them and the target point has the cut's eta_e (a similarity
    keeps it; rules 0-2), and a closing rule's target is the front vertex it closes onto."""
    _, choices, _ = recorded
    seen = set()
    for c in choices:
        five = c.state[:10].reshape(5, 2)
        np.testing.assert_allclose(five[2:4], [[0, 0], [1, 0]], atol=1e-9)
        # rules 0-2 rebuilt (rule 3's fourth corner may snap to a front vertex)
        corners = {0: (1, 2, 3, None), 1: (1, 2, 3, 4), 2: (0, 1, 2, 3)}.get(c.rule)
        if corners is not None:
            quad = np.array([c.point if j is None else five[j] for j in corners], float)
            assert quad_quality(quad) == pytest.approx(c.quality, abs=1e-9)
        if c.rule == Rule.CLOSE_RIGHT:
            np.testing.assert_allclose(c.point, five[4], atol=1e-9)
        if c.rule == Rule.CLOSE_LEFT:
            np.testing.assert_allclose(c.point, five[0], atol=1e-9)
        seen.add(c.rule)
    assert Rule.ADD_VERTEX in seen


def test_choice_samples_have_the_sample_columns(recorded):
    _, choices, _ = recorded
    frame = choice_samples(choices, "r1:kite")
    assert list(frame.columns) == COLUMNS and len(frame) == len(choices)
    assert frame["type"].tolist() == [c.rule for c in choices]
    only = choice_samples(choices, "r1:kite", rules=(0,))
    assert set(only["type"]) == {0} and len(only) == sum(c.rule == 0 for c in choices)
    assert list(choice_samples([], "x").columns) == COLUMNS


def test_a_search_round_learns_the_choices_and_drops_the_a2c_samples(recorded):
    mesh, choices, _ = recorded
    a2c = choice_samples(choices, "a2c:7")
    domains = [parse_domain(grid_rectangle(8, 4).tolist(), "rect")]
    policy = load_shipped_policy()
    cfg = EvolveConfig(teacher="search", samples="evolved")
    extraction = ExtractionConfig(second_ring_draws=0)
    _, grown, record = evolve_round(
        policy, a2c, domains, 1, cfg, extraction, FNN, MesherConfig()
    )
    assert set(grown["source"]) == {"r1:rect"} and record["samples"] == len(grown) > 0
    kept = evolve_round(
        policy, a2c, domains, 1, replace(cfg, samples="cumulative"), extraction, FNN,
        MesherConfig(),
    )[1]  # fmt: skip
    assert len(kept) == len(a2c) + len(grown)


@given(star_polygons() | walk_polygons())
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_recording_on_random_polygons(ring):
    """On random polygons: recording leaves the mesh as it is, the kept choices are quads of
    the mesh, each once, in its order (backtracking and absorbs included), and a closing
    rule's target is the front vertex it closes onto."""
    domain = parse_domain(ring.tolist(), "random")
    cfg = MesherConfig(cleanup=False, size_pull=0.0)  # the point in S_t's frame
    try:
        plain = mesh_domain(domain, load_shipped_policy(), cfg)
    except MeshingError:
        return  # a domain this one call does not finish (the ladder would go on)
    choices: list = []
    mesh = mesh_domain(domain, load_shipped_policy(), cfg, choices=choices)
    np.testing.assert_array_equal(mesh.quads, plain.quads)
    elements = [c.element for c in choices]
    assert elements == sorted(set(elements)) and len(choices) <= len(mesh.quads)
    for c in choices:
        five = c.state[:10].reshape(5, 2)
        if c.rule == Rule.CLOSE_RIGHT:
            np.testing.assert_allclose(c.point, five[4], atol=1e-9)
        elif c.rule == Rule.CLOSE_LEFT:
            np.testing.assert_allclose(c.point, five[0], atol=1e-9)
        assert np.isfinite(c.point).all() and 0.0 < c.quality <= 1.0 + 1e-12
