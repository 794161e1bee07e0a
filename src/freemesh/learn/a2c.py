"""Advantage actor-critic for element extraction: Algorithm 1 of the paper, in one file.

The network (Fig. 11): the 16 numbers of ``S_t`` -> one shared hidden layer (128, ReLU) ->
an actor head giving the two means of the normal distributions of the new point's local
``x, y`` (variance fixed to 1) and a critic head giving ``V(S_t)``. With ``rule_head`` a third
head gives four logits for the rule type (:class:`freemesh.extraction.rules.Rule`), the
extension the paper leaves to "the next version".

Every environment step does one TD(0) update (Algorithm 1, lines 8-10):

* ``td_error = R_{t+1} + gamma * V(S_{t+1}) * (1 - done) - V(S_t)`` (eq. 12), the estimate of
  the advantage, with ``V(S_{t+1})`` bootstrapped (no gradient through it);
* critic: minimise ``0.5 * td_error^2``, i.e. ``w += beta * td_error * grad V(S_t)`` (eq. 11);
* actor: minimise ``-td_error * log pi(A_t | S_t)``, i.e. ``theta += alpha * td_error *
  grad log pi`` (eq. 10), ``log pi`` the normal log-density of the *unclipped* sampled point
  (the environment gets it clipped to ``[-1.5, 1.5]``, Experiment 1) plus, with the rule head,
  the categorical log-probability of the rule. The point's term is left out when the sampled
  rule ignores the point (rules 1 and 2): it does not change the expected gradient (the point
  had no effect) and only adds noise. One optimiser step on the sum (``alpha == beta``, the
  paper's single learning rate).

A truncated episode (``max_steps``) bootstraps from its last state; only a full domain counts as
``done``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from torch import nn

from freemesh.extraction.rules import Rule, Tolerances
from freemesh.geom.domain import Domain
from freemesh.io.domain_files import load_domain
from freemesh.io.files import atomic_write
from freemesh.io.progress import progress
from freemesh.io.project_domains import TRAINING_DOMAINS
from freemesh.learn.env import MeshEnv

#: Quality thresholds of Fig. 25: elements with eta_e above each are counted per episode.
QUALITY_THRESHOLDS = {
    "elements_q0": 0.0,
    "elements_q03": 0.3,
    "elements_q05": 0.5,
    "elements_q07": 0.7,
}

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


@dataclass(frozen=True)
class A2CConfig:
    """Training settings; the paper's (Experiment 1) where it gives them, except the rule head
    and the automatic closure, which the ``paper`` profile turns off."""

    #: Domains an episode is drawn from (the paper's training plate, Fig. 23a).
    domains: tuple[str, ...] = TRAINING_DOMAINS
    hidden: int = 128  #: nodes of the shared hidden layer
    lr: float = 1e-4  #: learning rate, actor and critic alike (alpha = beta)
    gamma: float = 0.99  #: reward discount rate
    action_std: float = 1.0  #: standard deviation of both normal distributions (fixed)
    action_limit: float = 1.5  #: sampled coordinates are clipped to [-limit, limit]
    episodes: int = 1000  #: M of Algorithm 1
    max_steps: int = 200  #: T of Algorithm 1: steps (valid or not) per episode
    #: Also learn the rule type (4 logits); the paper's agent places a point only (rule 0).
    rule_head: bool = True
    #: Close four-vertex loops automatically (freemesh.learn.env); not in the paper.
    auto_close: bool = True
    #: Validity thresholds of the environment's elements (snap 0: no snapping, as the paper).
    tolerances: Tolerances = field(default_factory=Tolerances)
    seed: int = 0  #: network initialisation, action sampling and episode seeds
    optimizer: Literal["adam", "sgd"] = "adam"  #: the paper does not say which it used
    keep_meshes: bool = True  #: keep every episode's nodes/quads/qualities in its record


class ActorCritic(nn.Module):
    """Shared hidden layer, actor (two means), critic (V) and optional rule logits (Fig. 11)."""

    def __init__(self, hidden: int = 128, rule_head: bool = False, n_inputs: int = 16) -> None:
        super().__init__()
        self.hidden, self.rule_head, self.n_inputs = hidden, rule_head, n_inputs
        self.shared = nn.Linear(n_inputs, hidden)
        self.actor = nn.Linear(hidden, 2)
        self.critic = nn.Linear(hidden, 1)
        self.rule = nn.Linear(hidden, len(Rule)) if rule_head else None

    def forward(self, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
        """``(mu (..., 2), V (...,), rule logits (..., 4) or None)`` for states ``(..., 16)``."""
        h = torch.relu(self.shared(s))
        logits = self.rule(h) if self.rule is not None else None
        return self.actor(h), self.critic(h).squeeze(-1), logits

    def arch(self) -> dict:
        return {"hidden": self.hidden, "rule_head": self.rule_head, "n_inputs": self.n_inputs}


def log_prob(
    mu: torch.Tensor,
    logits: torch.Tensor | None,
    a_raw: torch.Tensor,
    rule: int | None,
    action_std: float,
) -> torch.Tensor:
    """``log pi(A_t | S_t)``: Normal(mu, std) density of the point, plus the rule's log-prob.

    The point's density is left out when ``rule`` ignores the point (rules 1 and 2).
    """
    uses_point = rule is None or Rule(rule) not in (Rule.CLOSE_RIGHT, Rule.CLOSE_LEFT)
    total = torch.zeros((), dtype=mu.dtype)
    if uses_point:
        z = a_raw - mu
        norm = 2.0 * (math.log(action_std) + _LOG_SQRT_2PI)
        total = torch.dot(z, z) * (-0.5 / action_std**2) - norm
    if logits is not None and rule is not None:
        total = total + torch.log_softmax(logits, dim=-1)[int(rule)]
    return total


def td_update(
    model: ActorCritic,
    optimizer: torch.optim.Optimizer,
    s,
    a_raw,
    rule: int | None,
    r: float,
    s_next,
    done: bool,
    gamma: float,
    action_std: float,
) -> dict[str, float]:
    """One TD(0) actor-critic update on one transition (eq. 10-12, Algorithm 1 lines 8-10).

    ``s``, ``s_next`` are 16-vectors, ``a_raw`` the unclipped sampled point, ``rule`` the sampled
    rule (None without the rule head), ``done`` whether ``s_next`` is terminal (domain full).
    Returns ``td_error``, ``critic_loss``, ``actor_loss``, ``value`` (V(S_t)) and ``log_prob``.
    """
    states = torch.from_numpy(np.stack([np.asarray(s), np.asarray(s_next)]).astype(np.float32))
    mu, value, logits = model(states)
    # eq. 12; V(S_{t+1}) is the bootstrapped target, no gradient flows through it.
    td_error = r + (gamma * (1.0 - float(done))) * value[1].detach() - value[0]
    advantage = td_error.detach()
    a = torch.from_numpy(np.asarray(a_raw, dtype=np.float32))
    logp = log_prob(mu[0], None if logits is None else logits[0], a, rule, action_std)
    # critic: 0.5 td^2 has gradient -td * grad V(S_t) (eq. 11); actor: -td * grad log pi (eq. 10).
    loss = 0.5 * td_error * td_error - advantage * logp
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    delta, lp = advantage.item(), logp.item()
    return {
        "td_error": delta,
        "critic_loss": 0.5 * delta * delta,
        "actor_loss": -delta * lp,
        "value": value[0].item(),
        "log_prob": lp,
    }


def episode_seed(seed: int, episode: int) -> int:
    """The environment's reset seed for one episode, derived from the run seed."""
    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])


def train(
    domains: Domain | list[Domain] | str | Path,
    config: A2CConfig | None = None,
    log: Callable[[dict], None] | None = None,
) -> tuple[ActorCritic, list[dict]]:
    """Algorithm 1: ``config.episodes`` episodes of per-step TD updates.

    Returns the trained network and one record per episode: ``episode``, ``return`` (undiscounted
    sum of rewards), ``elements`` and ``elements_q0/q03/q05/q07`` (elements with eta_e above
    0, 0.3, 0.5, 0.7, Fig. 25), ``steps``, ``valid_steps``, ``terminated`` (domain full),
    ``domain``, ``mean_abs_td_error`` and, with ``keep_meshes``, the episode's mesh
    ``nodes``, ``quads`` and ``qualities`` (numpy). ``log(record)`` is called after each episode.
    The records hold no timings, so the same seed and config give identical records.
    """
    cfg = config or A2CConfig()
    if isinstance(domains, str | Path):
        domains = load_domain(domains)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a 16-128-2 network: one thread is fastest
    try:
        torch.manual_seed(cfg.seed)
        model = ActorCritic(cfg.hidden, cfg.rule_head)
        if cfg.optimizer == "adam":
            # The fused CPU kernel is ~3x faster than the default for this tiny network.
            optimizer: torch.optim.Optimizer = torch.optim.Adam(
                model.parameters(), lr=cfg.lr, fused=True
            )
        elif cfg.optimizer == "sgd":
            optimizer = torch.optim.SGD(model.parameters(), lr=cfg.lr)
        else:
            raise ValueError(f"unknown optimizer {cfg.optimizer!r} (use 'adam' or 'sgd')")
        rng = np.random.default_rng(cfg.seed)
        env = MeshEnv(
            domains, cfg.max_steps, cfg.rule_head, cfg.action_limit, cfg.tolerances, cfg.auto_close
        )
        records = []
        for episode in progress(range(cfg.episodes), "A2C episodes", unit="episode"):
            record = _run_episode(env, model, optimizer, rng, cfg, episode)
            records.append(record)
            if log is not None:
                log(record)
    finally:
        torch.set_num_threads(threads)
    return model, records


def _run_episode(env: MeshEnv, model, optimizer, rng, cfg: A2CConfig, episode: int) -> dict:
    s, info = env.reset(seed=episode_seed(cfg.seed, episode))
    ret, steps, valid, abs_td = 0.0, 0, 0, 0.0
    terminated = truncated = False
    while not (terminated or truncated):
        a_raw, rule = _sample(model, s, rng, cfg)
        point = np.clip(a_raw, -cfg.action_limit, cfg.action_limit).astype(np.float32)
        action = {"rule": rule, "point": point} if cfg.rule_head else point
        s_next, r, terminated, truncated, step_info = env.step(action)
        out = td_update(
            model, optimizer, s, a_raw, rule, r, s_next, terminated, cfg.gamma, cfg.action_std
        )
        ret += r
        steps += 1
        valid += step_info["valid"]
        abs_td += abs(out["td_error"])
        s = s_next
    nodes, quads, qualities = env.episode_mesh()
    record = {
        "episode": episode,
        "return": ret,
        "elements": len(quads),
        **{k: int(np.count_nonzero(qualities > t)) for k, t in QUALITY_THRESHOLDS.items()},
        "steps": steps,
        "valid_steps": valid,
        "terminated": bool(terminated),
        "domain": info["domain"],
        "mean_abs_td_error": abs_td / max(steps, 1),
    }
    if cfg.keep_meshes:
        record |= {"nodes": nodes, "quads": quads, "qualities": qualities}
    return record


def _sample(model: ActorCritic, s: np.ndarray, rng: np.random.Generator, cfg: A2CConfig):
    """``A_t ~ pi(. | S_t)``: the unclipped point and the rule (None without the rule head)."""
    with torch.inference_mode():
        mu, _, logits = model(torch.from_numpy(s))
    a_raw = (mu.numpy().astype(np.float64) + cfg.action_std * rng.standard_normal(2)).astype(
        np.float32
    )
    rule = None
    if logits is not None:
        p = torch.softmax(logits.double(), dim=-1).numpy()
        rule = int(min(np.searchsorted(np.cumsum(p), rng.random() * p.sum()), len(p) - 1))
    return a_raw, rule


# ------------------------------------------------------------------------------ persistence


def save(model: ActorCritic, path: str | Path, config: A2CConfig | None = None) -> None:
    """The network's state dict and, as JSON, its architecture (and the training config);
    written atomically."""
    meta = {"arch": model.arch(), "config": asdict(config) if config is not None else None}
    blob = {"state_dict": model.state_dict(), "meta": json.dumps(meta)}
    atomic_write(path, lambda tmp: torch.save(blob, tmp))


def load(path: str | Path) -> ActorCritic:
    """A network written by :func:`save`."""
    blob = torch.load(Path(path), weights_only=True)
    meta = json.loads(blob["meta"])
    model = ActorCritic(**meta["arch"])
    model.load_state_dict(blob["state_dict"])
    return model


def summary(records: list[dict], window: int = 100) -> dict:
    """Fig. 25's four counts (and return, elements) averaged over the first and last episodes."""
    keys = ["return", "elements", "elements_q0", "elements_q03", "elements_q05", "elements_q07"]
    w = min(window, len(records))
    out: dict = {"episodes": len(records), "window": w}
    for part, chunk in (("first", records[:w]), ("last", records[-w:])):
        for k in keys:
            out[f"{part}_{k}"] = float(np.mean([r[k] for r in chunk])) if chunk else 0.0
    out["qualifying_episodes"] = int(sum(r["elements_q07"] > 20 for r in records))
    out["finished_episodes"] = int(sum(bool(r.get("terminated")) for r in records))
    return out
