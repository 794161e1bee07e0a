"""The FNN policy approximator (paper eq. 20-21): state -> rule type and point.

``[type, P] = f(S_t)`` with ``S_t`` the 16 numbers of
:data:`freemesh.extraction.state.STATE_COLUMNS`. Two losses:

* ``"paper"`` — eq. 21: the mean of ``(x - x~)^2 + (y - y~)^2 + (type - type~)^2``, the type
  regressed as a number over the rules the samples hold (0-2 in the paper) and rounded to the
  nearest at inference;
* ``"classify"`` — cross-entropy on the type (one logit per rule) plus ``point_weight`` times
  the squared error on the point.

Training standardises the inputs, holds out whole *elements* (all samples of an element go to
the same side, so the held-out loss measures generalisation, not memory of near-duplicate
rows), and stops early when the held-out loss has not improved for ``patience`` epochs,
keeping the best weights. Given ``init`` it continues from a trained policy's weights and input
scaling (the paper's self-evolution trains "the same FNN model" again). The result is a numpy
:class:`~freemesh.extraction.policy.MLPPolicy` (output layout defined there).

The network trains in float32 through :mod:`freemesh.learn.dense`, whose sums have one fixed
order (torch's kernels differ by CPU and thread count): the same samples and seed give the same
policy file on every x86-64 CPU and with any ``threads``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np
import pandas as pd

from freemesh.extraction.policy import MLPPolicy, n_outputs, split_outputs
from freemesh.extraction.rules import Rule
from freemesh.extraction.state import STATE_COLUMNS
from freemesh.io.progress import progress
from freemesh.learn import dense

#: Rule logits of the classify head: one per rule, whichever the samples hold.
N_RULES = len(Rule)


@dataclass(frozen=True)
class FNNConfig:
    hidden: tuple[int, ...] = (64, 128, 64, 32, 16)  #: Table 8's best structure
    loss: Literal["classify", "paper"] = "classify"  #: "paper" is eq. 21
    lr: float = 1e-3
    batch_size: int = 512
    max_epochs: int = 100
    patience: int = 12
    val_fraction: float = 0.15
    point_weight: float = 1.0  #: weight of the point's squared error against the type loss
    seed: int = 0
    #: Threads of the training kernels (these machines have two cores); speed only, the
    #: policy is the same with any number.
    threads: int = 2


def build_network(hidden: tuple[int, ...], n_out: int, seed: int = 0) -> dense.Layers:
    """Fresh float32 layers from the 16 state numbers through ``hidden`` to ``n_out`` outputs,
    drawn from a stream of their own (``spawn_key``: apart from the held-out split's and the
    shuffles' streams of the same seed)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))
    return dense.init_layers(rng, [len(STATE_COLUMNS), *hidden, n_out], np.float32)


def network_from(policy: MLPPolicy) -> dense.Layers:
    """Float32 layers holding a policy's weights (the inverse of :func:`export`)."""
    return [
        (np.asarray(w, np.float32).copy(), np.asarray(b, np.float32).copy())
        for w, b in zip(policy.weights, policy.biases, strict=True)
    ]


def split_by_element(samples: pd.DataFrame, fraction: float, seed: int) -> np.ndarray:
    """A boolean held-out mask that keeps every element's samples on one side."""
    groups = samples["source"].astype(str) + "#" + samples["element"].astype(str)
    unique = np.array(sorted(set(groups)))
    rng = np.random.default_rng(seed)
    n_val = max(1, round(fraction * len(unique))) if len(unique) > 1 else 0
    held = set(rng.permutation(unique)[:n_val].tolist())
    return groups.isin(held).to_numpy()


def sample_origins(samples: pd.DataFrame) -> dict[str, int]:
    """How many samples come from A2C episodes and how many from self-evolution meshes."""
    from_a2c = int(samples["source"].astype(str).str.startswith("a2c:").sum())
    return {"samples_a2c": from_a2c, "samples_evolved": len(samples) - from_a2c}


@dataclass(frozen=True)
class _Head:
    name: str  # "classify" or "regress"
    n_rules: int
    point_weight: float

    def loss(
        self, out: np.ndarray, rule: np.ndarray, point: np.ndarray
    ) -> tuple[float, np.ndarray, np.ndarray]:
        """The batch's mean loss, its gradient at the outputs ``out`` and each sample's squared
        point error. Means are ``math.fsum``s, correctly rounded whatever the order."""
        n = len(out)
        kind, pt = split_outputs(out, self.name, self.n_rules)
        diff = pt.astype(np.float64) - point
        se = diff[:, 0] * diff[:, 0] + diff[:, 1] * diff[:, 1]
        grad = np.zeros(out.shape)
        _, grad_pt = split_outputs(grad, self.name, self.n_rules)
        if self.name == "classify":
            # cross-entropy: -log softmax(kind)[rule], gradient softmax - onehot(rule)
            logp, p = dense.log_softmax(kind)
            rows = np.arange(n)
            loss = -math.fsum(logp[rows, rule]) / n + self.point_weight * math.fsum(se) / n
            grad[:, : self.n_rules] = p
            grad[rows, rule] -= 1.0
            grad[:, : self.n_rules] /= n
            grad_pt[...] = (2.0 * self.point_weight / n) * diff
        else:
            # eq. 21: squared errors of x, y and the type as a number, summed, averaged
            miss = kind.astype(np.float64) - rule
            loss = math.fsum(se + miss * miss) / n
            grad[:, 0] = (2.0 / n) * miss
            grad_pt[...] = (2.0 / n) * diff
        return loss, grad.astype(np.float32), se

    def predicted_rule(self, out: np.ndarray) -> np.ndarray:
        kind, _ = split_outputs(out, self.name, self.n_rules)
        if self.name == "classify":
            return kind.argmax(axis=1)
        return np.clip(np.round(kind), 0, self.n_rules - 1).astype(np.int64)


def train_fnn(
    samples: pd.DataFrame,
    config: FNNConfig | None = None,
    log: Callable[[dict], None] | None = None,
    init: MLPPolicy | None = None,
) -> tuple[MLPPolicy, list[dict]]:
    """Train on a sample table (experience extraction's columns); returns policy and history.

    With ``init`` the network starts from that policy (same structure, head and input scaling)
    instead of fresh weights.
    """
    cfg = config or FNNConfig()
    if len(samples) < 2:
        raise ValueError("need at least two samples to train")
    x = samples[STATE_COLUMNS].to_numpy(np.float32, copy=True)
    rule = samples["type"].to_numpy(np.int64, copy=True)
    point = samples[["x", "y"]].to_numpy(np.float32, copy=True)
    held = split_by_element(samples, cfg.val_fraction, cfg.seed)
    train = ~held
    if init is not None:
        head = _Head(init.head, init.n_rules, cfg.point_weight)
        mean, std = init.mean.astype(np.float32), init.std.astype(np.float32)
        layers = network_from(init)
    else:
        name = "classify" if cfg.loss == "classify" else "regress"
        # eq. 21 regresses the type as a number: its range is the rules the samples hold.
        head = _Head(name, N_RULES if name == "classify" else int(rule.max()) + 1, cfg.point_weight)
        mean = x[train].mean(axis=0)
        std = x[train].std(axis=0)
        std = np.where(std < 1e-6, 1.0, std)  # constant inputs (P_0, P_r1) pass unscaled
        layers = build_network(tuple(cfg.hidden), n_outputs(head.name, head.n_rules), cfg.seed)
    xs = (x - mean) / std
    opt = dense.Adam(dense.flat(layers), lr=cfg.lr)
    tr_idx = np.flatnonzero(train)
    va_idx = np.flatnonzero(held)
    check_idx = va_idx if len(va_idx) else tr_idx
    shuffle = np.random.default_rng(np.random.SeedSequence(cfg.seed, spawn_key=(2,)))
    best: tuple[float, dense.Layers, int] = (math.inf, layers, -1)
    history: list[dict] = []
    with dense.threads(cfg.threads):
        for epoch in progress(range(cfg.max_epochs), "FNN epochs", unit="epoch"):
            order = tr_idx[shuffle.permutation(len(tr_idx))]
            total = 0.0
            for s in range(0, len(order), cfg.batch_size):
                b = order[s : s + cfg.batch_size]
                acts = dense.forward(layers, xs[b])
                loss, g_out, _ = head.loss(acts[-1], rule[b], point[b])
                opt.step(dense.flat(dense.backward(layers, acts, g_out)))
                total += loss * len(b)
            record = {"epoch": epoch, "loss": total / max(len(tr_idx), 1)}
            record |= _evaluate(layers, head, xs, rule, point, check_idx)
            history.append(record)
            if log:
                log(record)
            if record["val_loss"] < best[0] - 1e-7:
                best = (record["val_loss"], [(w.copy(), c.copy()) for w, c in layers], epoch)
            elif epoch - best[2] >= cfg.patience:
                break
        layers = best[1]
        final = _evaluate(layers, head, xs, rule, point, check_idx)
    meta = {
        # threads changes the speed only: left out, so that the file does not depend on it
        "config": {k: v for k, v in asdict(cfg).items() if k != "threads"},
        "samples": len(samples),
        **sample_origins(samples),
        "train_samples": int(train.sum()),
        "val_samples": int(held.sum()),
        "best_epoch": best[2],
        "warm_start": init is not None,
        **{k: float(v) for k, v in final.items()},
    }
    return export(layers, head.name, head.n_rules, mean, std, meta), history


def _evaluate(layers: dense.Layers, head: _Head, xs, rule, point, idx) -> dict:
    out = dense.forward(layers, xs[idx])[-1]
    loss, _, se = head.loss(out, rule[idx], point[idx])
    acc = int(np.count_nonzero(head.predicted_rule(out) == rule[idx])) / len(idx)
    rmse = math.sqrt(math.fsum(se) / len(idx))
    return {"val_loss": loss, "val_type_accuracy": acc, "val_point_rmse": rmse}


def export(layers: dense.Layers, head: str, n_rules: int, mean, std, meta: dict) -> MLPPolicy:
    """The numpy policy of trained layers (``head`` "classify" or "regress")."""
    weights = tuple(w.astype(np.float64) for w, _ in layers)
    biases = tuple(b.astype(np.float64) for _, b in layers)
    return MLPPolicy(
        weights, biases, head, np.asarray(mean, float), np.asarray(std, float), n_rules, meta
    )
