"""Each stage's headline figures: its ``metrics.json``, what ``dvc exp show`` lists.

``dvc exp show`` makes a column of every key of every metrics file, named by the key alone
while no other file has it (else ``<file>:<key>``), and cannot fold or shorten them. So a
stage's ``metrics.json`` holds only a few figures, and everything else it measured goes to the
``summary.json`` beside it (a DVC-cached plain output: ``dvc metrics show <file>`` reads it in
the workspace, ``dvc exp apply <experiment>`` brings an experiment's).

The figures that make the comparison table have flat, unique, short keys; the table is
``dvc exp show --drop '.*[./]|Created|domains|final_round'``, which leaves out every name with
a ``.`` or a ``/`` — the parameters (``fnn.hidden``), the dependencies (``src/...``) and the
nested figures below — and fits a 200-column terminal:

=====================  ==============================================================
``a2c``                ``return``, ``q07``: the last 100 episodes' mean return and
                       elements above quality 0.7 per episode (Fig. 25)
``samples``            ``samples``: the samples extracted from the A2C episodes
``fnn``                ``accuracy``: the rule (type) accuracy on held-out samples
``eval``               the seven metrics' means over the domains FreeMesh finished
                       (``singularity``, ``quality``, ``min_angle`` and ``max_angle``
                       — their deviations from 90 degrees —, ``jacobian``, ``stretch``,
                       ``taper``), ``finished`` (domains), ``elem_per_s`` (elements per
                       second) and ``round``, the evolution round evaluated
=====================  ==============================================================

Figures that repeat — one set per evolution round, one per Gmsh method, one per non-learned
policy of the ablation — are nested (``evolve.score``, ``delquad.quality``,
``ablation.random.singularity``): a table of them would grow with the rounds, while
``dvc metrics show`` aligns the rounds' files in the same columns and ``dvc exp diff`` names
each by its file.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

#: The evaluation's column for each of the seven metrics (:data:`freemesh.assess.evaluation.SEVEN`).
EVAL_NAMES = {
    "singularity": "singularity",
    "element_quality": "quality",
    "min_angle_dev": "min_angle",
    "max_angle_dev": "max_angle",
    "scaled_jacobian": "jacobian",
    "stretch": "stretch",
    "taper": "taper",
}


def a2c(summary: Mapping[str, Any]) -> dict[str, float]:
    """From :func:`freemesh.learn.a2c.summary`: the last window's return and elements > 0.7."""
    return {"return": float(summary["last_return"]), "q07": float(summary["last_elements_q07"])}


def samples(count: int) -> dict[str, int]:
    return {"samples": int(count)}


def fnn(meta: Mapping[str, Any]) -> dict[str, float]:
    """From a trained policy's ``meta``: the held-out type accuracy."""
    return {"accuracy": float(meta["val_type_accuracy"])}


def evolve(record: Mapping[str, Any]) -> dict[str, dict[str, float]]:
    """From a round's record: Table 6's counts and the validation score that ranks rounds."""
    keys = {"elements": "total_elements", "valid": "valid_elements", "samples": "samples"}
    out = {k: int(record[v]) for k, v in keys.items()}
    return {"evolve": out | {"score": float(record["score"])}}


def evaluate(
    means: Mapping[str, float] | None,
    finished: int,
    round_number: int,
    ablation: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict:
    """The chosen policy's means (``None`` when it finished no domain), count and speed; with
    ``ablation`` (:func:`freemesh.assess.evaluation.learning_gain` per non-learned policy),
    nested under ``ablation``, each policy's learning gain in singularity and element quality
    (positive: the learned policy did better; the rest is in ``summary.json``)."""
    out: dict[str, float] = {}
    if means is not None:
        out = {short: float(means[long]) for long, short in EVAL_NAMES.items()}
    out["finished"] = int(finished)
    if means is not None:
        out["elem_per_s"] = float(means["elements_per_second"])
    out["round"] = int(round_number)
    if ablation:
        out["ablation"] = {name: _gain(a) for name, a in ablation.items()}
    return out


def _gain(a: Mapping[str, Any]) -> dict[str, float]:
    gain = a["gain"] or {}  # none: no domain finished by both
    return {EVAL_NAMES[m]: float(gain[m]) for m in ("singularity", "element_quality") if m in gain}


def baselines(summary: Mapping[str, Mapping[str, float]]) -> dict[str, dict[str, float]]:
    """Per Gmsh method: its mean element quality and quads."""
    return {
        method: {"quality": float(m["element_quality"]), "quads": float(m["quads"])}
        for method, m in summary.items()
    }
