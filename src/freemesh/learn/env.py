"""The meshing environment of the RL formulation (paper, "Formulation of the element extraction
problem"): a gymnasium environment whose state is ``S_t`` (eq. 2), whose action places the new
point of an element in the local frame (eq. 13) and whose reward is eq. 18.

One step:

1. the reference vertex ``P_0`` is the front vertex with the least interior angle
   (:meth:`freemesh.extraction.front.Front.reference_vertex`);
2. the action's point, given in the local frame of ``P_0`` (origin ``P_0``, unit x along
   ``P_0 -> P_r1``, the unmeshed region at positive y, see :mod:`freemesh.extraction.state`),
   is mapped to global coordinates and the rule's quad is proposed there
   (:func:`freemesh.extraction.rules.propose`);
3. an invalid quad (Fig. 13, :func:`freemesh.extraction.rules.check`) earns ``-0.1`` and
   changes nothing; a valid one earns ``sqrt(eta_e * eta_b)`` (eq. 14-18,
   :func:`freemesh.extraction.rules.evaluate`) and is cut off the front;
4. **automatic closure** (``auto_close``, on by default; not in the paper): after a valid cut,
   every loop of exactly four vertices that forms a valid quad is closed by that quad
   (:func:`freemesh.extraction.closures.four_loop_closure`). A point-only agent (rule 0
   alone) cannot close a four-vertex loop by itself — rule 0 on a four-loop leaves a
   four-loop — so without this no episode could finish. The closing quad's reward (eq. 18;
   ``eta_b = 1`` since it leaves no boundary) is added to the step's reward, and its ``eta_e``
   is appended to :attr:`MeshEnv.element_qualities`. With ``auto_close=False`` the reward is
   eq. 18 exactly, as in the paper, and an episode ends full only by a rule that closes.

Observation: the 16 numbers of ``S_t`` in the local frame, ``float32``, **clipped to
[-10, 10]** so that a very short edge ``P_0 P_r1`` (which scales everything up) cannot produce
huge or non-finite inputs; the declared space is ``Box(-inf, inf, (16,))`` but every observation
lies in ``[-10, 10]``. Once the domain is full (``terminated``) there is no reference vertex and
the observation is all zeros.

Actions: without the rule head, ``Box(-action_limit, action_limit, (2,))``, the new point of rule
0 (``P_l1, P_0, P_r1, P``), the paper's setting. With ``rule_head=True``, a ``Dict`` with
``"rule"`` (``Discrete(4)``, :class:`freemesh.extraction.rules.Rule`) and ``"point"`` (the
same Box); rules 1 and 2 ignore the point, rule 3 takes it as the corner next to ``P_r1`` of a
parallelogram on ``P_0 P_r1``. ``tolerances`` are the validity thresholds of
:class:`freemesh.extraction.rules.Tolerances`; ``snap=0`` turns snapping off (the paper's
action places a new point, never an existing vertex).

Episodes end with ``terminated`` when the front is empty and with ``truncated`` when the step
count (valid and invalid steps alike) reaches ``max_steps`` without the domain being full, or,
with ``patience``, after ``patience`` invalid steps in a row (the authors' environment ends an
episode after 100 consecutive failures; ``max_steps`` is then a hard cap).

``closure`` chooses the automatic closure: ``"every"`` (above: every valid four-loop, its quad
rewarded by eq. 18) or ``"last"``, the authors' environment: only the front's last loop, when it
has four vertices, is closed by its quad, which earns no reward of its own. ``completion_reward``
(the authors' +10) is added to the reward of the step that leaves the domain full.
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from freemesh.extraction import rules, state
from freemesh.extraction.closures import four_loop_closure
from freemesh.extraction.front import Front
from freemesh.extraction.rules import Rule, Tolerances
from freemesh.geom.domain import Domain
from freemesh.geom.quality import INVALID_REWARD, reward

#: Observations are clipped to this magnitude (see the module docstring).
OBS_CLIP = 10.0


class MeshEnv(gym.Env):
    """All-quad element extraction on one domain, or one drawn per episode from several."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        domains: Domain | list[Domain],
        max_steps: int = 300,
        rule_head: bool = False,
        action_limit: float = 1.5,
        tolerances: Tolerances = rules.DEFAULT_TOLERANCES,
        auto_close: bool = True,
        patience: int | None = None,
        closure: Literal["every", "last"] = "every",
        completion_reward: float = 0.0,
    ) -> None:
        super().__init__()
        self.domains: list[Domain] = [domains] if isinstance(domains, Domain) else list(domains)
        if not self.domains:
            raise ValueError("MeshEnv needs at least one domain")
        if max_steps < 1:
            raise ValueError("max_steps must be at least 1")
        self.max_steps = int(max_steps)
        self.rule_head = bool(rule_head)
        self.action_limit = float(action_limit)
        self.tolerances = tolerances
        self.auto_close = bool(auto_close)
        if patience is not None and patience < 1:
            raise ValueError("patience must be at least 1 (or None)")
        if closure not in ("every", "last"):
            raise ValueError(f"closure must be 'every' or 'last', not {closure!r}")
        self.patience = None if patience is None else int(patience)
        self.closure = closure
        self.completion_reward = float(completion_reward)
        self.observation_space = spaces.Box(-np.inf, np.inf, (16,), np.float32)
        point = spaces.Box(-self.action_limit, self.action_limit, (2,), np.float32)
        if self.rule_head:
            self.action_space = spaces.Dict({"rule": spaces.Discrete(len(Rule)), "point": point})
        else:
            self.action_space = point
        self.domain: Domain = self.domains[0]
        self.front: Front = Front.from_domain(self.domain)
        self.element_qualities: list[float] = []
        self.steps = 0
        self.failures = 0  #: invalid steps in a row
        self._obs, self._frame = self._observe()

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if len(self.domains) > 1:
            self.domain = self.domains[int(self.np_random.integers(len(self.domains)))]
        else:
            self.domain = self.domains[0]
        self.front = Front.from_domain(self.domain)
        self.element_qualities = []
        self.steps = 0
        self.failures = 0  #: invalid steps in a row
        self._obs, self._frame = self._observe()
        return self._obs.copy(), {"domain": self.domain.name, "elements": 0}

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.front.done:
            raise RuntimeError("step() called on a finished episode; call reset()")
        rule, point = self._decode(action)
        v = self.front.reference_vertex()
        point_global = None if point is None else self._frame.to_global(point)
        cand = rules.propose(self.front, v, rule, point_global, self.tolerances)
        validity = rules.check(self.front, cand, self.tolerances)
        self.steps += 1
        eta_e = eta_b = 0.0
        if validity.ok:
            eta_e, eta_b = rules.evaluate(self.front, cand)
            r = reward(eta_e, eta_b, True)
            rules.apply(self.front, cand)
            self.element_qualities.append(eta_e)
            if self.auto_close:
                r += self._close_four_loops() if self.closure == "every" else self._close_last()
            if self.front.done and self.completion_reward:
                r += self.completion_reward
            self._obs, self._frame = self._observe()
            self.failures = 0
        else:
            r = INVALID_REWARD
            self.failures += 1
        terminated = self.front.done
        stalled = self.patience is not None and self.failures >= self.patience
        truncated = (not terminated) and (self.steps >= self.max_steps or stalled)
        info = {
            "eta_e": float(eta_e),
            "eta_b": float(eta_b),
            "valid": bool(validity.ok),
            "reason": validity.reason,
            "elements": len(self.front.elements),
        }
        return self._obs.copy(), float(r), terminated, truncated, info

    # ------------------------------------------------------------------ results

    def episode_mesh(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(nodes (N, 2), quads (Q, 4) int, qualities (Q,))`` of the elements made so far."""
        nodes = np.array(self.front.nodes, dtype=np.float64)
        quads = np.asarray(self.front.elements, dtype=np.int64).reshape(-1, 4)
        qualities = np.asarray(self.element_qualities, dtype=np.float64)
        return nodes, quads, qualities

    # ------------------------------------------------------------------ internals

    def _decode(self, action) -> tuple[Rule, np.ndarray | None]:
        if self.rule_head:
            rule = Rule(int(np.asarray(action["rule"]).reshape(())))
            raw = action["point"]
        else:
            rule, raw = Rule.ADD_VERTEX, action
        if rule in (Rule.CLOSE_RIGHT, Rule.CLOSE_LEFT):
            return rule, None
        point = np.asarray(raw, dtype=np.float64).reshape(2)
        return rule, np.clip(point, -self.action_limit, self.action_limit)

    def _observe(self) -> tuple[np.ndarray, state.LocalFrame | None]:
        if self.front.done:
            return np.zeros(16, dtype=np.float32), None
        s, frame = state.observe(self.front, self.front.reference_vertex())
        return np.clip(s, -OBS_CLIP, OBS_CLIP).astype(np.float32), frame

    def _close_last(self) -> float:
        """Close the front's last loop if it has four vertices and is a valid quad (the
        authors' environment); the quad earns no reward of its own: 0."""
        if len(self.front.loops) == 1 and len(self.front.loops[0]) == 4:
            cand = four_loop_closure(self.front, 0, self.tolerances)
            if cand is not None:
                eta_e, _ = rules.evaluate(self.front, cand)
                rules.apply(self.front, cand)
                self.element_qualities.append(eta_e)
        return 0.0

    def _close_four_loops(self) -> float:
        """Close every loop of four vertices that is a valid quad; the summed reward."""
        total = 0.0
        closed = True
        while closed:
            closed = False
            for k, lp in enumerate(self.front.loops):
                cand = four_loop_closure(self.front, k, self.tolerances) if len(lp) == 4 else None
                if cand is None:
                    continue
                eta_e, eta_b = rules.evaluate(self.front, cand)
                rules.apply(self.front, cand)
                self.element_qualities.append(eta_e)
                total += reward(eta_e, eta_b, True)
                closed = True
                break  # loop indices changed: scan again
        return total
