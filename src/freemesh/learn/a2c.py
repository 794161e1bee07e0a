"""Advantage actor-critic for element extraction: Algorithm 1 of the paper, in one file.

The network (Fig. 11): the 16 numbers of ``S_t`` -> one shared hidden layer (128, ReLU) ->
an actor head giving the two means of the normal distributions of the new point's local
``x, y`` (variance fixed to 1, as the paper says, or with ``learn_std`` a learnt log standard
deviation per coordinate, state-independent and starting at ``log(action_std)``, as the
authors' stable-baselines A2C has it) and a critic head giving ``V(S_t)``. With ``rule_head`` a
third head gives four logits for the rule type (:class:`freemesh.extraction.rules.Rule`);
``rules`` masks some of them out (probability 0: the paper's actor simulates rules 0-2).

Every environment step does one TD(0) update (Algorithm 1, lines 8-10):

* ``td_error = R_{t+1} + gamma * V(S_{t+1}) * (1 - done) - V(S_t)`` (eq. 12), the estimate of
  the advantage, with ``V(S_{t+1})`` bootstrapped (no gradient through it);
* critic: minimise ``0.5 * td_error^2``, i.e. ``w += beta * td_error * grad V(S_t)`` (eq. 11);
* actor: minimise ``-td_error * log pi(A_t | S_t)``, i.e. ``theta += alpha * td_error *
  grad log pi`` (eq. 10), ``log pi`` the normal log-density of the *unclipped* sampled point
  (the environment gets it clipped to ``[-1.5, 1.5]``, Experiment 1) plus, with the rule head,
  the categorical log-probability of the rule. The point's term is left out when the sampled
  rule ignores the point (rules 1 and 2): it does not change the expected gradient (the point
  had no effect) and only adds noise. With ``learn_std``, ``d log pi / d log sigma_i =
  (a_i - mu_i)^2 / sigma_i^2 - 1``, and the log sigmas are one more array of the same
  optimiser. One optimiser step on the sum (``alpha == beta``, the paper's single learning
  rate).

A truncated episode (``max_steps``, or ``patience`` invalid steps in a row) bootstraps from its
last state; only a full domain counts as ``done``.

The gradients are written out (:func:`td_update`) and computed in float64 by
:mod:`freemesh.learn.dense`, whose sums have one fixed order: the same seed gives the same
episodes and network on every x86-64 CPU and with any thread count, which torch's kernels did
not (the first differing float changes a sampled action, hence every later episode).
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import torch

from freemesh.extraction.rules import Rule, Tolerances
from freemesh.geom.domain import Domain
from freemesh.io.domain_files import load_domain
from freemesh.io.files import atomic_write
from freemesh.io.progress import progress
from freemesh.io.project_domains import TRAINING_DOMAINS
from freemesh.learn import dense
from freemesh.learn.env import MeshEnv

#: Quality thresholds of Fig. 25: elements with eta_e above each are counted per episode.
QUALITY_THRESHOLDS = {
    "elements_q0": 0.0,
    "elements_q03": 0.3,
    "elements_q05": 0.5,
    "elements_q07": 0.7,
}

#: ln sqrt(2 pi), correctly rounded (a literal: libm's ``log`` may differ by CPU).
_LOG_SQRT_2PI = 0.9189385332046727


@dataclass(frozen=True)
class A2CConfig:
    """Training settings; the paper's (Experiment 1) where it gives them, except the rule head
    over four rules and the automatic closure of every four-loop (FreeMesh's); the ``paper``
    profile has the authors' code's versions instead (rules 0-2, the last loop, +10) and its
    learnt sigma and no-progress T (docs/paper.md)."""

    #: Domains an episode is drawn from (the paper's training plate, Fig. 23a).
    domains: tuple[str, ...] = TRAINING_DOMAINS
    hidden: int = 128  #: nodes of the shared hidden layer
    lr: float = 1e-4  #: learning rate, actor and critic alike (alpha = beta)
    gamma: float = 0.99  #: reward discount rate
    action_std: float = 1.0  #: standard deviation of both normal distributions (the start)
    #: Learn a log standard deviation per coordinate (state-independent, from log(action_std)),
    #: as the authors' stable-baselines A2C does; off: fixed at action_std, as the paper says.
    learn_std: bool = False
    action_limit: float = 1.5  #: sampled coordinates are clipped to [-limit, limit]
    episodes: int = 1000  #: M of Algorithm 1
    max_steps: int = 200  #: T of Algorithm 1: steps (valid or not) per episode (patience: a cap)
    #: Invalid steps in a row that end an episode (the authors' env: 100); None: max_steps only.
    patience: int | None = None
    #: Also learn the rule type (4 logits); without it the agent places a point only (rule 0).
    rule_head: bool = True
    #: The rules the rule head may choose (the others get probability 0); Fig. 11's: 0-2.
    rules: tuple[int, ...] = (0, 1, 2, 3)
    #: Close four-vertex loops automatically (freemesh.learn.env); not in the paper's text.
    auto_close: bool = True
    #: Which: every valid four-loop, eq. 18 rewarded; last: the front's last, unrewarded (authors').
    closure: Literal["every", "last"] = "every"
    #: Added to the reward of the step that fills the domain (the authors' env: 10).
    completion_reward: float = 0.0
    #: Validity thresholds of the environment's elements (snap 0: no snapping, as the paper).
    tolerances: Tolerances = field(default_factory=Tolerances)
    seed: int = 0  #: network initialisation, action sampling and episode seeds
    optimizer: Literal["adam", "sgd"] = "adam"  #: the paper does not say which it used
    keep_meshes: bool = True  #: keep every episode's nodes/quads/qualities in its record

    def __post_init__(self) -> None:
        rules = tuple(int(r) for r in self.rules)
        if not rules or len(set(rules)) != len(rules) or not set(rules) <= {int(r) for r in Rule}:
            raise ValueError(f"rules must be distinct rules among 0-3, not {list(self.rules)}")
        object.__setattr__(self, "rules", tuple(sorted(rules)))
        if self.patience is not None and self.patience < 1:
            raise ValueError("patience must be at least 1 (or null)")


#: Fields added after the first policy files: written into a saved config only when they differ
#: from their defaults, so that a network trained without them gives the same file as before.
_LATER_FIELDS = {"learn_std", "patience", "rules", "closure", "completion_reward"}


#: Columns of the network's last layer: the actor's two means, the critic's V, the rule logits.
MU, VALUE, LOGITS = slice(0, 2), 2, slice(3, 3 + len(Rule))


class ActorCritic:
    """Fig. 11's network: ``h = relu(S_t W_shared + b_shared)`` (``hidden`` nodes), then one
    linear layer on ``h`` whose outputs are the actor's two means, the critic's ``V(S_t)`` and,
    with the rule head, four rule logits (columns :data:`MU`, :data:`VALUE`, :data:`LOGITS`).

    The heads share one matrix because every output is its own sum over ``h``: joined or apart,
    the numbers are the same. float64 numpy through :mod:`freemesh.learn.dense`, not torch, so
    that every CPU computes the same floats (that module says why). ``seed`` draws the initial
    weights (as ``torch.nn.Linear`` would) from a stream of their own.

    With ``learn_std`` the actor also has :attr:`log_std`, one log standard deviation per
    coordinate, independent of the state (stable-baselines' ``log_std``), ``log_std_init`` at
    first; the optimiser updates it after the layers' arrays.
    """

    def __init__(
        self,
        hidden: int = 128,
        rule_head: bool = False,
        n_inputs: int = 16,
        seed: int = 0,
        learn_std: bool = False,
        log_std_init: float = 0.0,
    ) -> None:
        self.hidden, self.rule_head, self.n_inputs = hidden, rule_head, n_inputs
        self.learn_std = bool(learn_std)
        n_out = LOGITS.stop if rule_head else VALUE + 1
        # spawn_key: apart from the actions' stream (seed) and the episodes' ([seed, episode]).
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))
        self.layers = dense.init_layers(rng, [n_inputs, hidden, n_out], np.float64)
        self.log_std = np.full(2, float(log_std_init)) if self.learn_std else None

    def parameters(self) -> list[np.ndarray]:
        """The arrays the optimiser updates in place (the log sigmas last)."""
        return dense.flat(self.layers) + ([self.log_std] if self.learn_std else [])

    def std(self) -> np.ndarray | None:
        """``sigma = exp(log_std)`` per coordinate (:func:`freemesh.learn.dense.exp`), or None
        for a fixed standard deviation."""
        if self.log_std is None:
            return None
        return np.array([dense.exp(float(x)) for x in self.log_std])

    def __call__(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """``(mu (..., 2), V (...,), rule logits (..., 4) or None)`` for states ``(..., 16)``."""
        s = np.asarray(s, dtype=np.float64)
        out = dense.forward(self.layers, s.reshape(-1, self.n_inputs))[-1]
        out = out.reshape(*s.shape[:-1], out.shape[-1])
        return out[..., MU], out[..., VALUE], out[..., LOGITS] if self.rule_head else None

    def state_dict(self) -> dict[str, np.ndarray]:
        """Views of the parameters under the names and layouts of a torch ``nn.Linear`` per
        head (``shared``, ``actor``, ``critic``, ``rule``; weights ``(outputs, inputs)``)."""
        (w_shared, b_shared), (w_out, b_out) = self.layers
        heads = {"actor": MU, "critic": slice(VALUE, VALUE + 1)}
        if self.rule_head:
            heads["rule"] = LOGITS
        out = {"shared.weight": w_shared.T, "shared.bias": b_shared}
        for name, cols in heads.items():
            out |= {f"{name}.weight": w_out[:, cols].T, f"{name}.bias": b_out[cols]}
        if self.learn_std:
            out["actor.log_std"] = self.log_std
        return out

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        mine = self.state_dict()
        if set(state) != set(mine):
            raise ValueError(f"state dict keys {sorted(state)} are not {sorted(mine)}")
        for name, view in mine.items():
            view[...] = np.asarray(state[name], dtype=np.float64)

    def arch(self) -> dict:
        out = {"hidden": self.hidden, "rule_head": self.rule_head, "n_inputs": self.n_inputs}
        return out | ({"learn_std": True} if self.learn_std else {})


def log_prob(
    mu: np.ndarray,
    logits: np.ndarray | None,
    a_raw: np.ndarray,
    rule: int | None,
    action_std: float,
    log_std: np.ndarray | None = None,
    rules: tuple[int, ...] | None = None,
) -> tuple[float, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """``log pi(A_t | S_t)``, Normal(mu, sigma) density of the point plus the rule's log-prob,
    and its gradients with respect to ``mu``, the logits (None without the rule head) and
    ``log_std`` (None when sigma is fixed).

    sigma is ``action_std`` for both coordinates, or ``exp(log_std)`` per coordinate when
    ``log_std`` is given: then ``d log pi / d log sigma_i = z_i^2 / sigma_i^2 - 1``, ``z = a -
    mu``. ``rules`` (all four if None) are the rules the head may choose: the softmax is over
    their logits only, the others get probability 0 and gradient 0. The point's density is left
    out when ``rule`` ignores the point (rules 1 and 2).
    """
    uses_point = rule is None or Rule(rule) not in (Rule.CLOSE_RIGHT, Rule.CLOSE_LEFT)
    total = 0.0
    grad_mu = np.zeros(2)
    grad_log_std = None if log_std is None else np.zeros(2)
    if uses_point and log_std is None:
        z = np.asarray(a_raw, dtype=np.float64) - mu
        norm = 2.0 * (dense.log(action_std) + _LOG_SQRT_2PI)
        total = float(z[0] * z[0] + z[1] * z[1]) * (-0.5 / action_std**2) - norm
        grad_mu = z / action_std**2  # d log N(a; mu, std) / d mu
    elif uses_point:
        z = np.asarray(a_raw, dtype=np.float64) - mu
        var = np.array([dense.exp(2.0 * float(x)) for x in log_std])  # sigma^2
        q = z * z / var
        total = float((-0.5 * q[0] - log_std[0]) + (-0.5 * q[1] - log_std[1]))
        total -= 2.0 * _LOG_SQRT_2PI
        grad_mu = z / var
        grad_log_std = q - 1.0  # d/d log sigma of (-z^2 / (2 sigma^2) - log sigma)
    grad_logits = None
    if logits is not None:
        grad_logits = np.zeros(len(logits))
        if rule is not None:
            allowed = list(range(len(logits)) if rules is None else rules)
            logp, p = dense.log_softmax(logits[allowed].reshape(1, -1))
            k = allowed.index(int(rule))
            total += float(logp[0, k])
            # d log softmax(z)[k] / dz = onehot(k) - softmax(z), over the allowed logits
            grad_logits[allowed] = -p[0]
            grad_logits[int(rule)] += 1.0
    return total, grad_mu, grad_logits, grad_log_std


def td_update(
    model: ActorCritic,
    optimizer: dense.Adam | dense.SGD,
    s,
    a_raw,
    rule: int | None,
    r: float,
    s_next,
    done: bool,
    gamma: float,
    action_std: float,
    rules: tuple[int, ...] | None = None,
) -> dict[str, float]:
    """One TD(0) actor-critic update on one transition (eq. 10-12, Algorithm 1 lines 8-10).

    ``s``, ``s_next`` are 16-vectors, ``a_raw`` the unclipped sampled point, ``rule`` the sampled
    rule (None without the rule head), ``done`` whether ``s_next`` is terminal (domain full),
    ``rules`` the rules the head may choose (:func:`log_prob`). With the model's ``learn_std``
    its log sigmas take the step too. Returns ``td_error``, ``critic_loss``, ``actor_loss``,
    ``value`` (V(S_t)) and ``log_prob``.
    """
    states = np.stack([np.asarray(s, np.float64), np.asarray(s_next, np.float64)])
    acts = dense.forward(model.layers, states)
    out = acts[-1]
    # eq. 12; V(S_{t+1}) is the bootstrapped target, no gradient flows through it.
    td_error = float(r + (gamma * (1.0 - float(done))) * out[1, VALUE] - out[0, VALUE])
    advantage = td_error  # a constant in the actor's loss
    logits = out[0, LOGITS] if model.rule_head else None
    logp, grad_mu, grad_logits, grad_log_std = log_prob(
        out[0, MU], logits, a_raw, rule, action_std, model.log_std, rules
    )
    # The loss 0.5 td_error^2 - advantage * log pi at the outputs for S_t. Critic: its gradient
    # is -td_error * grad V(S_t), so a descent step is w += beta * td_error * grad V (eq. 11);
    # actor: -advantage * grad log pi, theta += alpha * td_error * grad log pi (eq. 10).
    g_out = np.zeros((1, out.shape[1]))
    g_out[0, VALUE] = -td_error
    g_out[0, MU] = -advantage * grad_mu
    if grad_logits is not None:
        g_out[0, LOGITS] = -advantage * grad_logits
    grads = dense.flat(dense.backward(model.layers, [a[:1] for a in acts], g_out))
    if model.learn_std:
        grads.append(-advantage * grad_log_std)
    optimizer.step(grads)
    return {
        "td_error": td_error,
        "critic_loss": 0.5 * td_error * td_error,
        "actor_loss": -advantage * logp,
        "value": float(out[0, VALUE]),
        "log_prob": logp,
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
    model = ActorCritic(
        cfg.hidden,
        cfg.rule_head,
        seed=cfg.seed,
        learn_std=cfg.learn_std,
        log_std_init=dense.log(cfg.action_std) if cfg.learn_std else 0.0,
    )
    if cfg.optimizer == "adam":
        optimizer: dense.Adam | dense.SGD = dense.Adam(model.parameters(), lr=cfg.lr)
    elif cfg.optimizer == "sgd":
        optimizer = dense.SGD(model.parameters(), lr=cfg.lr)
    else:
        raise ValueError(f"unknown optimizer {cfg.optimizer!r} (use 'adam' or 'sgd')")
    rng = np.random.default_rng(cfg.seed)
    env = MeshEnv(
        domains,
        cfg.max_steps,
        cfg.rule_head,
        cfg.action_limit,
        cfg.tolerances,
        cfg.auto_close,
        cfg.patience,
        cfg.closure,
        cfg.completion_reward,
    )
    records = []
    # A step's arithmetic takes microseconds: a second thread would only be waited for.
    with dense.threads(1):
        for episode in progress(range(cfg.episodes), "A2C episodes", unit="episode"):
            record = _run_episode(env, model, optimizer, rng, cfg, episode)
            records.append(record)
            if log is not None:
                log(record)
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
            model,
            optimizer,
            s,
            a_raw,
            rule,
            r,
            s_next,
            terminated,
            cfg.gamma,
            cfg.action_std,
            cfg.rules,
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
    if cfg.learn_std:  # sigma after the episode (a record key only then: old files unchanged)
        record |= dict(zip(("sigma_x", "sigma_y"), model.std().tolist(), strict=True))
    if cfg.keep_meshes:
        record |= {"nodes": nodes, "quads": quads, "qualities": qualities}
    return record


def _sample(model: ActorCritic, s: np.ndarray, rng: np.random.Generator, cfg: A2CConfig):
    """``A_t ~ pi(. | S_t)``: the unclipped point and the rule (None without the rule head)."""
    mu, _, logits = model(s)
    std = cfg.action_std if model.log_std is None else model.std()
    a_raw = (mu + std * rng.standard_normal(2)).astype(np.float32)
    rule = None
    if logits is not None:
        allowed = list(cfg.rules)  # the masked rules' probability is 0
        _, p = dense.log_softmax(logits[allowed].reshape(1, -1))
        p = p[0]
        k = int(min(np.searchsorted(np.cumsum(p), rng.random() * p.sum()), len(p) - 1))
        rule = allowed[k]
    return a_raw, rule


# ------------------------------------------------------------------------------ persistence


def save(model: ActorCritic, path: str | Path, config: A2CConfig | None = None) -> None:
    """The network's state dict (torch tensors, :meth:`ActorCritic.state_dict`'s names and
    layouts) and, as JSON, its architecture (and the training config); written atomically."""
    meta = {"arch": model.arch(), "config": _saved_config(config)}
    state = {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in model.state_dict().items()}
    buffer = io.BytesIO()
    # torch names the records inside the file after the file it writes to: through a buffer
    # they are "archive/...", not atomic_write's random temporary name, so the same network
    # gives the same bytes.
    torch.save({"state_dict": state, "meta": json.dumps(meta)}, buffer)
    data = buffer.getvalue()
    atomic_write(path, lambda tmp: tmp.write_bytes(data))


def _saved_config(config: A2CConfig | None) -> dict | None:
    """The config as saved: the :data:`_LATER_FIELDS` only where they are not the default."""
    if config is None:
        return None
    default = A2CConfig()
    return {
        k: v
        for k, v in asdict(config).items()
        if k not in _LATER_FIELDS or getattr(config, k) != getattr(default, k)
    }


def load(path: str | Path) -> ActorCritic:
    """A network written by :func:`save`."""
    blob = torch.load(Path(path), weights_only=True)
    meta = json.loads(blob["meta"])
    model = ActorCritic(**meta["arch"])
    model.load_state_dict({k: v.numpy() for k, v in blob["state_dict"].items()})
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
