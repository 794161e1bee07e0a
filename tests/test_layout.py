"""The package's architecture: subpackages by concern, imports one way, torch only in learning."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from freemesh.pipeline.deps import imported_modules

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = SRC / "freemesh"

#: What each part of the package may import (besides itself and freemesh.errors).
ALLOWED = {
    "geom": set(),
    "io": {"geom"},
    "extraction": {"geom", "io"},
    "learn": {"geom", "io", "extraction"},
    "assess": {"geom", "io", "extraction"},
    "pipeline": {"geom", "io", "extraction", "learn", "assess"},
    # The user-facing layer: the Python API, batches, the command line.
    "api": {"geom", "io", "extraction", "assess"},
    "batch": {"geom", "io", "extraction", "api"},  # each input through the API's front door
    "cli": {"geom", "io", "extraction", "learn", "assess", "pipeline", "api", "batch"},
}


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_imports_run_one_way():
    wrong = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(SRC).with_suffix("")
        here = _part(".".join(rel.parts))
        if here not in ALLOWED:
            continue  # freemesh/__init__.py, errors.py
        for module in imported_modules(path, SRC):
            there = _part(module)
            if there not in ("", here, "errors") and there not in ALLOWED[here]:
                wrong.append(f"{rel} imports {module}")
    assert wrong == []


def test_only_learning_imports_torch():
    offenders = [
        str(p.relative_to(SRC))
        for p in PACKAGE.rglob("*.py")
        if "import torch" in p.read_text() or "from torch" in p.read_text()
        if p.relative_to(PACKAGE).parts[0] != "learn"
    ]
    assert offenders == []
    # and meshing, evaluating and the command line run without loading it
    code = (
        "import sys, freemesh.cli, freemesh.extraction.attempts, freemesh.assess.evaluation; "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_no_module_is_over_600_lines():
    long = {
        str(p.relative_to(SRC)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > 600
    }
    assert long == {}


def test_every_compiled_function_is_a_stamped_kernel():
    """numba's cache knows only a function's own file: every file with compiled code is in the
    one stamp (freemesh.geom.compiled.KERNEL_FILES), and compiles through its decorator."""
    from freemesh.geom.compiled import KERNEL_FILES

    compiled = set()
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text()
        if "@kernel" in text or "njit(" in text:
            compiled.add(path.relative_to(PACKAGE).as_posix())
        # inline helpers are compiled into their callers; cached ones must be kernels
        assert "cache=True" not in text, path
    # freemesh.learn.dense calls no other file's compiled code: numba's own per-file cache
    # (tests/test_determinism.py checks it), outside the meshing kernels' stamp
    assert compiled == set(KERNEL_FILES) | {"learn/dense.py"}
