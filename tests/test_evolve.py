"""Self-evolution: one round meshes, extracts, grows the sample set and retrains."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
from shapes import grid_rectangle
from test_experience import grid_mesh

from freemesh.extraction.mesher import MesherConfig
from freemesh.geom.domain import parse_domain
from freemesh.io.domain_files import load_domain
from freemesh.learn.evolve import EvolveConfig, cap_samples, evolve_round
from freemesh.learn.experience import ExtractionConfig, extract_samples
from freemesh.learn.fnn import FNNConfig, train_fnn

DOMAINS = Path(__file__).resolve().parents[1] / "domains"
FNN = FNNConfig(hidden=(32, 16), max_epochs=15, patience=4, threads=1)


@pytest.fixture(scope="module")
def start():
    nodes, quads = grid_mesh(5, 5)
    extraction = ExtractionConfig(second_ring_draws=0)
    samples = extract_samples(nodes, quads, extraction, source="grid")
    policy, _ = train_fnn(samples, FNN)
    return policy, samples, extraction


def test_one_round_grows_the_samples_and_reports_table6(start):
    policy, samples, extraction = start
    domains = [
        load_domain(DOMAINS / "pentagon.json"),
        parse_domain(grid_rectangle(8, 4).tolist(), "rect"),
    ]
    cfg = EvolveConfig()
    new_policy, grown, record = evolve_round(
        policy, samples, domains, 1, cfg, extraction, FNN, MesherConfig()
    )
    assert set(record) >= {"round", "total_elements", "valid_elements", "samples"}
    assert record["failed_domains"] == 0
    assert record["total_elements"] >= record["valid_elements"] > 20
    assert len(grown) == len(samples) + record["samples"] > len(samples)
    assert set(grown["source"]) >= {"grid", "r1:pentagon", "r1:rect"}
    # deterministic
    again = evolve_round(policy, samples, domains, 1, cfg, extraction, FNN, MesherConfig())
    assert again[2] == record
    pd.testing.assert_frame_equal(again[1], grown)
    assert new_policy.meta["samples"] == len(grown)
    assert record["samples_a2c"] == 0 and record["samples_evolved"] == len(grown)


def test_the_paper_round_trains_the_same_network_on_the_last_meshing_only(start):
    policy, samples, extraction = start
    domains = [parse_domain(grid_rectangle(8, 4).tolist(), "rect")]
    cfg = EvolveConfig(
        samples="previous", warm_start=True, search="first", partial_meshes=True, teacher="mesher"
    )
    mesher = MesherConfig(fallback="plain", cleanup=False)
    few = replace(extraction, min_elements=3, threshold=0.4)  # a poor policy, a partial mesh
    new_policy, trained_on, record = evolve_round(
        policy, samples, domains, 1, cfg, few, FNN, mesher
    )
    assert set(trained_on["source"]) == {"r1:rect"} and len(trained_on) == record["samples"]
    assert new_policy.meta["warm_start"]
    assert [w.shape for w in new_policy.weights] == [w.shape for w in policy.weights]


def _table(n_a2c: int, n_evolved: int) -> pd.DataFrame:
    sources = [f"a2c:{i}" for i in range(n_a2c)] + [f"r1:d{i}" for i in range(n_evolved)]
    return pd.DataFrame({"source": sources, "element": range(len(sources))})


def test_the_cap_keeps_a_share_of_a2c_samples_and_the_newest_evolved():
    table = _table(60, 100)
    kept = cap_samples(table, cap=40, a2c_share=0.25, seed=0)
    assert len(kept) == 40
    from_a2c = kept["source"].str.startswith("a2c:")
    assert from_a2c.sum() == 10
    # the evolved samples kept are the newest ones, in order
    assert list(kept.loc[~from_a2c, "element"]) == list(range(130, 160))
    assert kept["element"].is_monotonic_increasing
    # fewer A2C samples than their share: all of them stay, evolved ones fill the rest
    few = cap_samples(_table(5, 100), cap=40, a2c_share=0.25, seed=0)
    assert few["source"].str.startswith("a2c:").sum() == 5 and len(few) == 40
    # under the cap nothing changes; the subset is seeded
    pd.testing.assert_frame_equal(cap_samples(table, 500, 0.25, 0), table)
    pd.testing.assert_frame_equal(cap_samples(table, 40, 0.25, 0), kept)
    assert cap_samples(table, 40, 0.0, 0)["source"].str.startswith("a2c:").sum() == 0


def test_validation_scores_completion_then_shape_times_size_fidelity_and_regularity(start):
    from freemesh.extraction.mesher import mesh_domain
    from freemesh.learn.evolve import validate

    policy, _, _ = start
    domain = parse_domain(grid_rectangle(6, 4).tolist(), "rect")
    n = len(mesh_domain(domain, policy, MesherConfig()).quads)
    exact = validate(policy, [domain], MesherConfig(), reference_counts=[n])
    half = validate(policy, [domain], MesherConfig(), reference_counts=[2 * n])
    assert exact["val_domains_meshed"] == half["val_domains_meshed"] == 1
    assert exact["val_size_fidelity"] == 1.0 and half["val_size_fidelity"] == 0.5

    def shape(record):  # the score less completion and the first-choice term
        return record["score"] - 1 - 0.25 * record["val_first_choice_rate"]

    regular = exact["val_regular_share"]
    assert 0.0 < regular <= 1.0
    assert abs(shape(exact) - exact["val_element_quality"] * regular) < 1e-12
    assert abs(shape(half) - shape(exact) / 2) < 1e-12
    # a domain that is not finished costs a whole point: completion comes first
    assert validate(policy, [domain], MesherConfig())["score"] > 1.0


def test_evolution_meshes_refined_and_random_domains_and_extracts_a_capped_choice(start):
    from freemesh.learn.evolve import evolution_domains

    cfg = EvolveConfig(
        domains=(str(DOMAINS / "pentagon.json"),), refine=(1, 2), random_domains=2,
        max_elements=40, teacher="cleaned",
    )  # fmt: skip
    domains = evolution_domains(cfg)
    assert [d.name for d in domains][:2] == ["pentagon", "pentagon-x2"]
    assert domains[1].n_boundary_edges == 2 * domains[0].n_boundary_edges
    assert len(domains) == 4 and domains[2].name == "star-0" and domains[3].name == "walk-1"
    assert [d.name for d in evolution_domains(cfg)] == [d.name for d in domains]  # seeded
    policy, samples, extraction = start
    few = replace(extraction, min_elements=3, threshold=0.4)
    _, _, record = evolve_round(
        policy, samples, domains[:2], 1, cfg, few, FNN, MesherConfig(choose="first")
    )
    assert record["valid_elements"] > 40
    chosen = record["samples"]
    everything = evolve_round(
        policy,
        samples,
        domains[:2],
        1,
        replace(cfg, max_elements=None),
        few,
        FNN,
        MesherConfig(choose="first"),
    )[2]["samples"]
    assert 0 < chosen < everything  # samples from 40 of the good elements only


def test_regular_share_and_regular_elements_by_hand():
    """A 3 x 3 grid: four interior nodes, all of valence 4 (share 1, every quad regular). A
    hexagon cut into three quads at its centre: one interior node, of valence 3 (share 0, no
    quad regular). Both side by side (disjoint): 4 of 5 interior nodes regular, the grid's nine
    quads regular and the hexagon's three not."""
    import numpy as np

    from freemesh.geom.mesh import Mesh
    from freemesh.learn.evolve import regular_elements, regular_share

    nodes, quads = grid_mesh(3, 3)
    grid = Mesh(nodes=nodes, quads=quads)
    assert regular_share(grid) == 1.0 and regular_elements(grid).all()
    t = np.radians(60 * np.arange(6))
    hexagon = np.r_[np.c_[np.cos(t), np.sin(t)] + [10.0, 0.0], [[10.0, 0.0]]]
    thirds = np.array([[6, 0, 1, 2], [6, 2, 3, 4], [6, 4, 5, 0]])
    hex_mesh = Mesh(nodes=hexagon, quads=thirds)
    assert regular_share(hex_mesh) == 0.0 and not regular_elements(hex_mesh).any()
    both = Mesh(nodes=np.r_[nodes, hexagon], quads=np.r_[quads, thirds + len(nodes)])
    assert abs(regular_share(both) - 4 / 5) < 1e-12
    assert regular_elements(both).tolist() == [True] * 9 + [False] * 3
