"""Policies: state ``S_t`` (eq. 2, local frame) -> rule type and point (eq. 20).

A policy maps the 16-number state to its rules in order of preference
(:class:`freemesh.extraction.rules.Rule`) and a point in the local frame (origin ``P_0``, unit
x along ``P_0 -> P_r1``, region at positive y); the mesher tries the rules in that order. Two
kinds:

* :class:`MLPPolicy` — the trained FNN, evaluated in numpy so that meshing needs no torch (and
  starts fast); read from the policy files of :mod:`freemesh.io.policy_files`.
* :class:`GeometricPolicy` — a hand-written reference rule (no learning): close with ``P_r2`` or
  ``P_l2`` when the corner is sharp, otherwise complete the parallelogram on ``P_l1, P_0, P_r1``.
  It exists to measure what learning adds, and is never the shipped policy.

The network's output layout is defined here once (:func:`n_outputs`, :func:`split_outputs`)
and shared by training (:mod:`freemesh.learn.fnn`): with the ``classify`` head the first
``n_rules`` outputs are rule logits and the next two the point; with the ``regress`` head (the
paper's eq. 21) output 0 is the rule type as a number, rounded to the nearest of
``0 .. n_rules - 1``, and outputs 1-2 the point.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from freemesh.extraction.kernels import mlp_forward
from freemesh.extraction.rules import Rule
from freemesh.io.policy_files import read_policy_file, write_policy_file

HEADS = ("classify", "regress")


def n_outputs(head: str, n_rules: int) -> int:
    """How many outputs the network has for a head."""
    return n_rules + 2 if head == "classify" else 3


def split_outputs(out: Any, head: str, n_rules: int) -> tuple[Any, Any]:
    """``(type part, point)`` of network outputs ``(..., n_outputs)``: the rule logits
    ``(..., n_rules)`` or the regressed type ``(...,)``, and the point ``(..., 2)``. Works on
    numpy arrays and torch tensors alike (plain slicing)."""
    if head == "classify":
        return out[..., :n_rules], out[..., n_rules : n_rules + 2]
    return out[..., 0], out[..., 1:3]


class Policy(Protocol):
    def rule_ranking(self, state: np.ndarray) -> tuple[list[Rule], np.ndarray]:
        """The rules from most to least preferred and the local point, for one 16-number
        state."""
        ...


@dataclass(frozen=True)
class MLPPolicy:
    """A feed-forward network: ReLU hidden layers, a linear output (layout: module docstring).

    ``mean``/``std`` standardise the input; ``meta`` records how it was trained.
    """

    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    head: str
    mean: np.ndarray
    std: np.ndarray
    n_rules: int = 4
    meta: dict | None = None

    def __post_init__(self) -> None:
        # The layers flattened for the compiled forward pass (one call a step).
        pairs = zip(self.weights, self.biases, strict=True)
        flat = [np.concatenate([w.ravel(), b]) for w, b in pairs]
        sizes = [self.weights[0].shape[0], *(w.shape[1] for w in self.weights)]
        object.__setattr__(self, "_params", np.concatenate(flat).astype(np.float64))
        object.__setattr__(self, "_sizes", np.asarray(sizes, dtype=np.int64))

    def forward(self, x: np.ndarray) -> np.ndarray:
        """The network's outputs for one input ``(16,)``, or for a batch ``(m, 16)``."""
        h = (np.asarray(x, dtype=np.float64) - self.mean) / self.std
        if h.ndim == 1:
            return mlp_forward(h, self._params, self._sizes)
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w + b
            if k < last:
                h = np.maximum(h, 0.0)
        return h

    def predict(self, state: np.ndarray) -> tuple[Rule, np.ndarray]:
        """The preferred rule and the local point."""
        ranking, point = self.rule_ranking(state)
        return ranking[0], point

    def rule_ranking(self, state: np.ndarray) -> tuple[list[Rule], np.ndarray]:
        """Rules from most to least preferred, and the point: the mesher's fallback order.

        The regress head ranks the rules by their distance from the regressed type.
        """
        order, point = self.rule_order(state)
        return [Rule(int(r)) for r in order], point

    def rule_order(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`rule_ranking` as an int64 array of rule numbers (the mesher's fast path)."""
        kind, point = split_outputs(self.forward(state), self.head, self.n_rules)
        if self.head == "classify":
            order = np.argsort(-kind, kind="stable")
        else:
            order = np.argsort(np.abs(np.arange(self.n_rules) - kind), kind="stable")
        return order.astype(np.int64), point

    def save(self, path: str | Path) -> None:
        header = {"head": self.head, "n_rules": self.n_rules, "meta": self.meta or {}}
        write_policy_file(path, self.weights, self.biases, self.mean, self.std, header)

    @classmethod
    def load(cls, path: str | Path) -> MLPPolicy:
        """A policy file checked whole (:func:`freemesh.io.policy_files.read_policy_file`):
        :class:`~freemesh.errors.PolicyError` for any damage."""
        f = read_policy_file(path, heads=HEADS, max_rules=len(Rule), n_outputs=n_outputs)
        header = f["header"]
        return cls(
            f["weights"],
            f["biases"],
            header["head"],
            f["mean"],
            f["std"],
            header["n_rules"],
            header.get("meta", {}),
        )


def shipped_policy_path() -> Path:
    return Path(str(resources.files("freemesh") / "policy_data" / "policy.npz"))


def shipped_policy_record() -> dict:
    """How the shipped policy was made: config, seeds, commit, sample counts, file hash."""
    path = shipped_policy_path().with_name("record.json")
    return json.loads(path.read_text(encoding="utf-8"))


def load_shipped_policy() -> MLPPolicy:
    """The pretrained policy that ships inside the package (see ``policy_data/record.json``)."""
    return MLPPolicy.load(shipped_policy_path())


@dataclass(frozen=True)
class GeometricPolicy:
    """A hand-written reference rule, for comparison with the learned one (not shipped).

    At a corner of angle ``a`` (at ``P_0``): below ``close_deg`` it closes the quad with
    whichever of ``P_r2``/``P_l2`` gives the squarer element; otherwise rule 0 with the point that
    completes the parallelogram ``P_l1, P_0, P_r1`` (pulled to unit distance along the bisector
    when the corner is wide).
    """

    close_deg: float = 75.0

    def rule_ranking(self, state: np.ndarray) -> tuple[list[Rule], np.ndarray]:
        pts = state.reshape(8, 2)
        l1 = pts[1]
        angle = math.degrees(math.atan2(l1[1], l1[0])) % 360.0
        if angle < self.close_deg:
            r2, l2 = pts[4], pts[0]
            right_first = abs(np.hypot(*(r2 - pts[3])) - 1.0) <= abs(np.hypot(*(l2 - l1)) - 1.0)
            closes = [Rule.CLOSE_RIGHT, Rule.CLOSE_LEFT]
            order = closes if right_first else closes[::-1]
            return [*order, Rule.ADD_VERTEX, Rule.ADD_TWO], pts[3] + l1
        if angle < 150.0:
            return [Rule.ADD_VERTEX, Rule.ADD_TWO, Rule.CLOSE_RIGHT, Rule.CLOSE_LEFT], pts[3] + l1
        # A flat corner: a unit square on the edge P_0 P_r1 (rule 3's point is its far corner).
        return [Rule.ADD_TWO, Rule.ADD_VERTEX, Rule.CLOSE_RIGHT, Rule.CLOSE_LEFT], np.ones(2)

    def predict(self, state: np.ndarray) -> tuple[Rule, np.ndarray]:
        rules_, point = self.rule_ranking(state)
        return rules_[0], point
