"""The evolution rounds a pipeline made (``data/evolve/r*/``) and which one to use.

Each round's folder holds ``policy.npz`` and ``summary.json`` (its row of Table 6 and its
validation figures; the ``metrics.json`` beside it holds the few that DVC shows). ``best`` is
the round with the highest validation ``score`` (ties to the later folder name), ``last`` the
highest round number.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from freemesh.errors import InputError


def read_rounds(evolve_dir: Path) -> list[tuple[Path, dict]]:
    """Every evolution round's folder and its ``summary.json``, in round order."""
    rounds = [
        (p.parent, yaml.safe_load(p.read_text()))
        for p in sorted(Path(evolve_dir).glob("r*/summary.json"))
    ]
    if not rounds:
        raise InputError(f"no evolution rounds under {evolve_dir}")
    return sorted(rounds, key=lambda r: (r[1].get("round", 0), str(r[0])))


def choose_round(rounds: list[tuple[Path, dict]], select: str) -> Path:
    """The folder of the round to evaluate and ship: ``select`` is "best" or "last"."""
    if select == "last":
        return rounds[-1][0]
    return max(rounds, key=lambda r: (r[1].get("score", 0.0), str(r[0] / "summary.json")))[0]
