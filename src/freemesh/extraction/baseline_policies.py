"""Non-learned policies, the ablation's baselines: what a learned policy is measured against.

A learned component earns its place only against policies that learned nothing, meshed by the
same code with the same settings (``evaluate.ablation``, ``benchmarks/ablation.py``):

``constant``
    An :class:`~freemesh.extraction.policy.MLPPolicy` of the given policy's shape (layers, head,
    input scaling) whose weights are all zero: its output is the last layer's bias whatever the
    state. The bias makes it propose, always, a unit square on ``P_0 P_r1`` in eq. 13's local
    frame: rule ``ADD_TWO`` (3) with the point (1, 1) — the corner next to ``P_r1``, one local
    unit (the mean chain edge) from it, at a right angle. The network has no output scaling
    (only the input is standardised), so the bias is the output: with the ``classify`` head the
    logits ``[0, 0, 0, 1]`` (rule 3 first, then 0, 1, 2) and the point ``(1, 1)``; with the
    ``regress`` head ``[3, 1, 1]``.
``geometric``
    :class:`~freemesh.extraction.policy.GeometricPolicy`, the hand-written rule.
``random``
    The given policy's shape with weights and biases drawn from normal distributions, each
    layer's weights (and biases) with the standard deviation of that layer's in the given
    policy, from ``seed``: an untrained network of the trained one's scale.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from freemesh.extraction.policy import GeometricPolicy, MLPPolicy, n_outputs
from freemesh.extraction.rules import Rule

#: The non-learned policies, in the order the tables print them.
BASELINE_POLICIES = ("constant", "geometric", "random")

#: The constant policy's proposal: a unit square on P_0 P_r1 (eq. 13's frame).
CONSTANT_RULE = Rule.ADD_TWO
CONSTANT_POINT = (1.0, 1.0)


def constant_policy(like: MLPPolicy) -> MLPPolicy:
    """``like``'s architecture with zero weights and the bias that proposes rule 3 at (1, 1)."""
    weights = tuple(np.zeros_like(w) for w in like.weights)
    biases = [np.zeros_like(b) for b in like.biases]
    width = n_outputs(like.head, like.n_rules)
    last = np.zeros(width)
    if like.head == "classify":
        if like.n_rules <= int(CONSTANT_RULE):
            raise ValueError(f"a policy of {like.n_rules} rules has no rule {int(CONSTANT_RULE)}")
        last[int(CONSTANT_RULE)] = 1.0
        last[like.n_rules : like.n_rules + 2] = CONSTANT_POINT
    else:
        last[0] = float(CONSTANT_RULE)
        last[1:3] = CONSTANT_POINT
    biases[-1] = last
    meta = {"baseline": "constant", "rule": int(CONSTANT_RULE), "point": list(CONSTANT_POINT)}
    return replace(like, weights=weights, biases=tuple(biases), meta=meta)


def random_policy(like: MLPPolicy, seed: int = 0) -> MLPPolicy:
    """``like``'s architecture, each layer drawn from N(0, that layer's standard deviation)."""
    rng = np.random.default_rng(seed)
    weights = tuple(rng.normal(0.0, float(np.std(w)), size=w.shape) for w in like.weights)
    biases = tuple(rng.normal(0.0, float(np.std(b)), size=b.shape) for b in like.biases)
    meta = {"baseline": "random", "seed": int(seed)}
    return replace(like, weights=weights, biases=biases, meta=meta)


def baseline_policy(name: str, like: MLPPolicy, seed: int = 0):
    """The non-learned policy ``name`` (:data:`BASELINE_POLICIES`), shaped like ``like``."""
    if name == "constant":
        return constant_policy(like)
    if name == "geometric":
        return GeometricPolicy()
    if name == "random":
        return random_policy(like, seed)
    raise ValueError(f"unknown baseline policy {name!r} (known: {', '.join(BASELINE_POLICIES)})")
