"""Shared fixtures: where the paper's domains live, and small named geometries."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import settings

# The property tests draw the same examples on every run, so CI passes or fails on the code,
# not on luck (a strip found by chance once failed CI); `pytest --hypothesis-profile explore`
# draws new ones.
settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile("ci")

REPO = Path(__file__).resolve().parents[1]
PAPER_DOMAINS = REPO.parent / "shared" / "benchmarks" / "paper_domains"


@pytest.fixture(scope="session")
def paper_domains() -> Path:
    if not PAPER_DOMAINS.is_dir():
        pytest.skip(f"paper domains not found at {PAPER_DOMAINS} (../shared/benchmarks absent)")
    return PAPER_DOMAINS
