"""FreeMesh: self-learning all-quad mesh generation by element extraction (FreeMesh-S)."""

from __future__ import annotations

import importlib
from typing import Any

from freemesh.errors import DomainError, InputError, MeshingError, PolicyError

__version__ = "0.1.0"
__all__ = ["DomainError", "InputError", "Mesh", "MeshingError", "PolicyError", "mesh"]


def __getattr__(name: str) -> Any:
    # The API loads the mesher (numba, the policy) only when it is used: `freemesh --help` and
    # `import freemesh` stay fast, and the pipeline's stages, which never use it, do not depend
    # on it (freemesh.pipeline.deps follows import statements).
    if name in ("mesh", "Mesh"):
        return getattr(importlib.import_module("freemesh.api"), name)
    raise AttributeError(f"module 'freemesh' has no attribute {name!r}")
