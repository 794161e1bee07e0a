"""Shared fixtures: where the paper's domains live, and small named geometries."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PAPER_DOMAINS = REPO.parent / "shared" / "benchmarks" / "paper_domains"


@pytest.fixture(scope="session")
def paper_domains() -> Path:
    if not PAPER_DOMAINS.is_dir():
        pytest.skip(f"paper domains not found at {PAPER_DOMAINS} (../shared/benchmarks absent)")
    return PAPER_DOMAINS
