"""The side-by-side evaluation: rows per domain and method, partial meshes, averages, report."""

from __future__ import annotations

import json

import numpy as np
from shapes import grid_rectangle

from freemesh.assess.evaluation import SEVEN, EvalConfig, averages, evaluate_domains
from freemesh.assess.report import write_report
from freemesh.extraction.mesher import MesherConfig
from freemesh.extraction.policy import GeometricPolicy


def _domain(tmp_path, w=6, h=4):
    path = tmp_path / "rect.json"
    path.write_text(json.dumps(grid_rectangle(w, h).tolist()))
    return path


def test_rows_per_method_with_the_policy_figures(tmp_path):
    rows, meshes = evaluate_domains(
        [_domain(tmp_path)], GeometricPolicy(), EvalConfig(repeats=1), keep_meshes=True
    )
    methods = set(rows["method"])
    assert methods == {
        "freemesh",
        "freemesh-raw",
        "gmsh-blossom",
        "gmsh-delquad",
        "gmsh-delquad-same",
        "freemesh-x2",
        "gmsh-fullquad",
    }
    fm = rows[rows["method"] == "freemesh"].iloc[0]
    assert fm["ok"] and fm["all_quad"] and fm["boundary_nodes_kept"]
    assert fm["attempt"] == 1 and 0 < fm["first_choice_rate"] <= 1
    assert abs(fm["coverage"] - 1.0) < 1e-9
    assert np.isnan(rows[rows["method"] == "gmsh-delquad"].iloc[0]["attempt"])
    avg = averages(rows)
    assert avg.loc["freemesh", "domains_meshed"] == 1 and set(SEVEN) <= set(avg.columns)
    text = write_report(rows, tmp_path / "report.md")
    assert "first proposal" in text and "Completeness" in text
    # The FE check: errors on every all-quad mesh (a 6 x 4 rectangle: small but finite), none
    # where there are triangles, and its table in the report.
    for row in rows.itertuples():
        assert np.isfinite(row.fe_h1_error) == bool(row.all_quad), row.method
    assert 0.0 < fm["fe_l2_error"] < fm["fe_h1_error"] < 1.0
    assert "Solution accuracy" in text
    # The all-quad pair: both on the 6 x 4 rectangle's boundary split in two (24 x 2 nodes
    # there), both all-quad, each with its node count; the report compares them.
    x2, gf = (rows[rows["method"] == m].iloc[0] for m in ("freemesh-x2", "gmsh-fullquad"))
    assert x2["all_quad"] and gf["all_quad"] and x2["boundary_nodes_kept"]
    assert x2["fe_nodes"] == meshes[("rect", "freemesh-x2")].nodes.shape[0]
    assert x2["fe_nodes"] > fm["fe_nodes"] and gf["fe_nodes"] > fm["fe_nodes"]
    assert "FreeMesh x2 against Gmsh all-quad on the 1 domains both solved" in text
    off = evaluate_domains([_domain(tmp_path)], GeometricPolicy(), EvalConfig(fe_accuracy=False))[0]
    assert off["fe_h1_error"].isna().all()


def test_a_domain_not_finished_is_described_by_its_partial_mesh(tmp_path, monkeypatch):
    import freemesh.assess.evaluation as evaluation
    from freemesh.errors import MeshingError
    from freemesh.extraction.attempts import mesh_until_done

    def stops_half_way(domain, policy, config=None, seed=0):
        full = mesh_until_done(domain, policy, config, seed)
        half = type(full)(full.nodes, full.quads[: len(full.quads) // 2], meta=full.meta)
        raise MeshingError("stuck half way", partial=half)

    monkeypatch.setattr(evaluation, "mesh_until_done", stops_half_way)
    rows, _ = evaluate_domains(
        [_domain(tmp_path, 8, 4)], GeometricPolicy(), EvalConfig(baselines=()), MesherConfig()
    )
    fm = rows[rows["method"] == "freemesh"].iloc[0]
    assert not fm["ok"] and fm["error"] == "stuck half way"
    (partial,) = rows[rows["method"] == "freemesh-partial"].itertuples()
    assert partial.ok and 0.3 < partial.coverage < 0.7 and partial.quads > 0
    avg = averages(rows)
    assert "freemesh" not in avg.index and avg.loc["freemesh-partial", "domains_meshed"] == 1
