"""The compiled step loop (:mod:`freemesh.extraction.step_kernels`) makes the Python loop's
choices: the same meshes, the same counts."""

from pathlib import Path

import numpy as np
import pytest

from freemesh.extraction import mesher, step_kernels
from freemesh.extraction.mesher import MesherConfig, mesh_domain
from freemesh.extraction.policy import load_shipped_policy
from freemesh.geom.quality import element_quality
from freemesh.io.domain_files import load_domain

DOMAINS = Path(__file__).resolve().parents[1] / "domains"
COUNTS = ("steps", "first_choice", "fallbacks", "relaxed", "backtracks", "star_closures",
          "absorbs", "quadrangulated", "checks", "rules")  # fmt: skip


def test_element_quality_of_six_loop_closures_is_numpys_float():
    rng = np.random.default_rng(3)
    for _ in range(3000):
        centre = rng.standard_normal(2) * rng.uniform(0.1, 100.0)
        turn = np.sort(rng.uniform(0.0, 2.0 * np.pi, 4))
        radius = rng.uniform(0.5, 1.5, 4) * rng.uniform(0.01, 50.0)
        quad = centre + np.c_[radius * np.cos(turn), radius * np.sin(turn)]
        assert step_kernels._element_quality(quad) == element_quality(quad[None])[0]


@pytest.mark.parametrize("name", ["plate_hole", "bottleneck", "val_blob", "test_keyhole"])
def test_compiled_and_python_step_loops_make_the_same_mesh(name, monkeypatch):
    domain = load_domain(DOMAINS / f"{name}.json")
    policy = load_shipped_policy()
    meshes = {}
    for loop in ("python", "compiled"):
        monkeypatch.setattr(mesher, "STEP_LOOP", loop)
        meshes[loop] = mesh_domain(domain, policy, MesherConfig())
    a, b = meshes["python"], meshes["compiled"]
    np.testing.assert_array_equal(a.quads, b.quads)
    np.testing.assert_array_equal(a.nodes, b.nodes)
    assert {k: a.meta[k] for k in COUNTS} == {k: b.meta[k] for k in COUNTS}
