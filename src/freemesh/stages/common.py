"""What every stage needs: its section of params.yaml and atomic output writing."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import yaml


def load_params(section: str, path: str | Path = "params.yaml") -> dict[str, Any]:
    with open(path, encoding="utf-8") as f:
        params = yaml.safe_load(f) or {}
    if section not in params:
        raise SystemExit(f"error: params.yaml has no '{section}' section")
    return params[section]


def write_json(data: Any, path: str | Path) -> None:
    """Write JSON atomically: a stage killed half-way leaves no half-written output."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.name}.tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n", encoding="utf-8")
    os.replace(tmp, p)
