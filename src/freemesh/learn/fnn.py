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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np
import pandas as pd
import torch
from torch import nn

from freemesh.extraction.policy import MLPPolicy, n_outputs, split_outputs
from freemesh.extraction.rules import Rule
from freemesh.extraction.state import STATE_COLUMNS
from freemesh.io.progress import progress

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
    threads: int = 2  #: torch threads (these machines have two cores)


def build_network(hidden: tuple[int, ...], n_out: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    width = len(STATE_COLUMNS)
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers.append(nn.Linear(width, n_out))
    return nn.Sequential(*layers)


def network_from(policy: MLPPolicy) -> nn.Sequential:
    """A torch network holding a policy's weights (the inverse of :func:`export`)."""
    hidden = tuple(w.shape[1] for w in policy.weights[:-1])
    net = build_network(hidden, policy.weights[-1].shape[1])
    linears = [m for m in net if isinstance(m, nn.Linear)]
    with torch.no_grad():
        for layer, w, b in zip(linears, policy.weights, policy.biases, strict=True):
            layer.weight.copy_(torch.from_numpy(np.asarray(w, np.float32).T))
            layer.bias.copy_(torch.from_numpy(np.asarray(b, np.float32)))
    return net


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

    def loss(self, out: torch.Tensor, rule: torch.Tensor, point: torch.Tensor) -> torch.Tensor:
        kind, pt = split_outputs(out, self.name, self.n_rules)
        se = ((pt - point) ** 2).sum(dim=1)
        if self.name == "classify":
            return nn.functional.cross_entropy(kind, rule) + self.point_weight * se.mean()
        # eq. 21: squared errors of x, y and the type as a number, summed, averaged over samples
        return (se + (kind - rule.float()) ** 2).mean()

    def predicted_rule(self, out: torch.Tensor) -> torch.Tensor:
        kind, _ = split_outputs(out, self.name, self.n_rules)
        if self.name == "classify":
            return kind.argmax(dim=1)
        return kind.round().clamp(0, self.n_rules - 1).long()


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
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    x = samples[STATE_COLUMNS].to_numpy(np.float32, copy=True)
    rule = samples["type"].to_numpy(np.int64, copy=True)
    point = samples[["x", "y"]].to_numpy(np.float32, copy=True)
    held = split_by_element(samples, cfg.val_fraction, cfg.seed)
    train = ~held
    if init is not None:
        head = _Head(init.head, init.n_rules, cfg.point_weight)
        mean, std = init.mean.astype(np.float32), init.std.astype(np.float32)
        net = network_from(init)
    else:
        name = "classify" if cfg.loss == "classify" else "regress"
        # eq. 21 regresses the type as a number: its range is the rules the samples hold.
        head = _Head(name, N_RULES if name == "classify" else int(rule.max()) + 1, cfg.point_weight)
        mean = x[train].mean(axis=0)
        std = x[train].std(axis=0)
        std = np.where(std < 1e-6, 1.0, std)  # constant inputs (P_0, P_r1) pass unscaled
        net = build_network(tuple(cfg.hidden), n_outputs(head.name, head.n_rules))
    xs = torch.from_numpy((x - mean) / std)
    rule_t = torch.from_numpy(rule)
    point_t = torch.from_numpy(point)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    tr_idx = np.flatnonzero(train)
    va_idx = np.flatnonzero(held)
    check_idx = va_idx if len(va_idx) else tr_idx
    gen = torch.Generator().manual_seed(cfg.seed)
    best = (math.inf, None, -1)
    history: list[dict] = []
    for epoch in progress(range(cfg.max_epochs), "FNN epochs", unit="epoch"):
        net.train()
        order = torch.from_numpy(tr_idx)[torch.randperm(len(tr_idx), generator=gen)]
        total = 0.0
        for s in range(0, len(order), cfg.batch_size):
            b = order[s : s + cfg.batch_size]
            loss = head.loss(net(xs[b]), rule_t[b], point_t[b])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(b)
        record = {"epoch": epoch, "loss": total / max(len(tr_idx), 1)}
        record |= _evaluate(net, head, xs, rule_t, point_t, check_idx)
        history.append(record)
        if log:
            log(record)
        if record["val_loss"] < best[0] - 1e-7:
            best = (record["val_loss"], {k: v.clone() for k, v in net.state_dict().items()}, epoch)
        elif epoch - best[2] >= cfg.patience:
            break
    net.load_state_dict(best[1])
    final = _evaluate(net, head, xs, rule_t, point_t, check_idx)
    meta = {
        "config": asdict(cfg),
        "samples": len(samples),
        **sample_origins(samples),
        "train_samples": int(train.sum()),
        "val_samples": int(held.sum()),
        "best_epoch": best[2],
        "warm_start": init is not None,
        **{k: float(v) for k, v in final.items()},
    }
    return export(net, head.name, head.n_rules, mean, std, meta), history


@torch.no_grad()
def _evaluate(net, head: _Head, xs, rule, point, idx) -> dict:
    net.eval()
    i = torch.from_numpy(idx)
    out = net(xs[i])
    loss = float(head.loss(out, rule[i], point[i]))
    acc = float((head.predicted_rule(out) == rule[i]).float().mean())
    _, pt = split_outputs(out, head.name, head.n_rules)
    rmse = float(((pt - point[i]) ** 2).sum(dim=1).mean().sqrt())
    return {"val_loss": loss, "val_type_accuracy": acc, "val_point_rmse": rmse}


def export(net: nn.Sequential, head: str, n_rules: int, mean, std, meta: dict) -> MLPPolicy:
    """The numpy policy of a torch network (``head`` "classify" or "regress")."""
    linears = [m for m in net if isinstance(m, nn.Linear)]
    weights = tuple(m.weight.detach().numpy().T.astype(np.float64) for m in linears)
    biases = tuple(m.bias.detach().numpy().astype(np.float64) for m in linears)
    return MLPPolicy(
        weights, biases, head, np.asarray(mean, float), np.asarray(std, float), n_rules, meta
    )
