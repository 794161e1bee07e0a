"""The ladder of mesher settings: the first rung that finishes wins; all failing is one error."""

from __future__ import annotations

from pathlib import Path

import pytest
from shapes import grid_rectangle
from test_mesher import check_mesh

from freemesh.errors import MeshingError
from freemesh.extraction.attempts import mesh_until_done, rung_config
from freemesh.extraction.cleanup import clean_up
from freemesh.extraction.mesher import LADDER, MesherConfig, Rung, mesh_domain
from freemesh.extraction.policy import GeometricPolicy
from freemesh.geom.domain import parse_domain
from freemesh.io.domain_files import load_domain

DOMAINS = Path(__file__).resolve().parents[1] / "domains"
# No quad can be as large as a thousand shortest segments squared: this rung always fails.
IMPOSSIBLE = Rung(1000.0)
RAW = MesherConfig(cleanup=False)


def test_rung_config_sets_the_area_floor():
    domain = parse_domain(grid_rectangle(4, 2).tolist())  # unit segments
    cfg = rung_config(domain, Rung(0.3, smallest_loop_first=True), MesherConfig())
    assert cfg.tolerances.min_area == pytest.approx(0.09)
    assert cfg.smallest_loop_first


def test_the_first_rung_that_finishes_gives_the_mesh():
    # The plain mesher (the paper's) has no closure that always exists, so a rung can fail.
    domain = load_domain(DOMAINS / "bracket.json")
    policy = GeometricPolicy()
    two = MesherConfig(
        fallback="plain", size_pull=0.0, ladder=(IMPOSSIBLE, LADDER[0]), cleanup=False
    )
    mesh = mesh_until_done(domain, policy, two)
    assert mesh.meta["attempt"] == 2 and mesh.meta["attempts"] == 2
    assert mesh.meta["seconds"] >= mesh.meta["seconds_last_attempt"]
    assert "cleanup" not in mesh.meta
    alone = mesh_domain(domain, policy, rung_config(domain, LADDER[0], two))
    assert (mesh.nodes == alone.nodes).all() and (mesh.quads == alone.quads).all()


def test_with_the_full_fallback_the_first_rung_always_finishes():
    """No policy quad is large enough under this area floor: every loop is quadrangulated
    (the closure that always exists), and the first rung finishes."""
    domain = load_domain(DOMAINS / "bracket.json")
    mesh = mesh_until_done(domain, GeometricPolicy(), MesherConfig(ladder=(IMPOSSIBLE,)))
    assert mesh.meta["attempt"] == 1 and mesh.meta["quadrangulated"] >= 1
    check_mesh(mesh, domain)


def test_the_mesh_that_finishes_is_cleaned_up_and_its_time_counted():
    domain = load_domain(DOMAINS / "bracket.json")
    raw = mesh_until_done(domain, GeometricPolicy(), RAW)
    mesh = mesh_until_done(domain, GeometricPolicy())
    expected = clean_up(raw, optimize_below=MesherConfig().optimize_below)
    assert (mesh.quads == expected.quads).all() and (mesh.nodes == expected.nodes).all()
    assert mesh.meta["cleanup"]["cost_after"] <= mesh.meta["cleanup"]["cost_before"]
    assert mesh.meta["seconds"] > mesh.meta["cleanup"]["seconds"] > 0


def test_no_rung_finishes_is_one_error_naming_each_attempt():
    domain = parse_domain(grid_rectangle(4, 2).tolist())
    never = MesherConfig(fallback="plain", ladder=(IMPOSSIBLE, IMPOSSIBLE))
    with pytest.raises(MeshingError, match="no attempt of 2 finished") as info:
        mesh_until_done(domain, GeometricPolicy(), never)
    text = str(info.value)
    assert "attempt 1:" in text and "attempt 2:" in text and "\n" not in text
    assert info.value.partial is not None  # what the last attempt made, for self-evolution
