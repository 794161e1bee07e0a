"""Start-up: the command line and the API load only what meshing a domain JSON needs. Each
check runs in a fresh interpreter (this one has imported everything the other tests use)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

#: Packages that meshing a domain JSON never needs: the learning stage's (torch, gymnasium),
#: the pipeline's (mlflow, pandas, hydra, dvc), plotting, other file formats (meshio for
#: .msh/.vtu/.inp, gmsh and its OCC reader, ezdxf, shapely for GeoJSON/WKT and regions) and
#: the finite-element check (scikit-fem).
HEAVY = (
    "torch",
    "gymnasium",
    "mlflow",
    "pandas",
    "pyarrow",
    "hydra",
    "omegaconf",
    "dvc",
    "matplotlib",
    "meshio",
    "gmsh",
    "ezdxf",
    "skfem",
    "shapely",
    "tqdm",
)


def loaded_after(code: str) -> set[str]:
    """The packages of :data:`HEAVY` that are in ``sys.modules`` after ``code`` runs in a
    fresh interpreter."""
    probe = (
        f"{code}\nimport json, sys\n"
        f"print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=600, check=False
    )
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


def test_importing_the_cli_and_the_api_loads_none_of_them():
    assert loaded_after("import freemesh.cli, freemesh.api, freemesh\nfreemesh.mesh") == set()


def domain_file(folder: Path, holes: bool) -> Path:
    """An L-shaped domain JSON, with a hole or without."""
    path = folder / ("holed.json" if holes else "plain.json")
    domain = {"outer": [[0, 0], [40, 0], [40, 15], [15, 15], [15, 30], [0, 30]]}
    if holes:
        domain["holes"] = [[[5, 5], [10, 5], [10, 10], [5, 10]]]
    path.write_text(json.dumps(domain))
    return path


#: A hole's checks (inside the outer ring, not inside another hole) use shapely's predicates.
EXPECTED = {False: set(), True: {"shapely"}}


@pytest.mark.slow
@pytest.mark.parametrize("holes", [False, True], ids=["plain", "with-a-hole"])
def test_freemesh_mesh_of_a_domain_json_loads_none_of_them(tmp_path, holes):
    out = tmp_path / "m.json"
    argv = ["mesh", str(domain_file(tmp_path, holes)), "-o", str(out)]
    code = f"from freemesh.cli import main\nassert main({argv!r}) == 0"
    assert loaded_after(code) == EXPECTED[holes]
    assert json.loads(out.read_text())["quads"]


@pytest.mark.slow
def test_the_api_meshing_a_domain_json_loads_none_of_them(tmp_path):
    code = (
        "import freemesh\n"
        f"m = freemesh.mesh({str(domain_file(tmp_path, False))!r})\n"
        "assert len(m.quads) > 0"
    )
    assert loaded_after(code) == set()
