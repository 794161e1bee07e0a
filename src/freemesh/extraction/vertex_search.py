"""The candidates at one front vertex: the policy asked in its frame, every candidate proposed,
tested and scored by the compiled kernel, and the one to cut chosen (the first acceptable, or
the best by eq. 18).

Used by :mod:`freemesh.extraction.mesher` for every step; ``cfg`` is its ``MesherConfig``
(``choose``, ``tolerances``, ``size_pull``), ``stats`` its ``MeshingStats`` (``checks``).
"""

from __future__ import annotations

import functools
import math
import threading
from dataclasses import replace

import numpy as np

from freemesh.extraction import candidate_kernels, rules, state
from freemesh.extraction.front import Front, Vertex
from freemesh.extraction.rules import Candidate, Rule, Tolerances
from freemesh.geom.quality import quad_quality
from freemesh.geom.sizefield import SizeField, pulled_unit


def at_vertex(
    front, v, policy, cfg, offsets, floor, banned, stats, sizes, dead=None
) -> tuple[Candidate | None, bool]:
    """The candidate to cut at ``v`` with reward at least ``floor``, and whether it is the
    policy's own first proposal: the first acceptable one in the fixed order
    (``cfg.choose == "first"``), or the best by eq. 18 times the size factor (``"best"``, the
    kernel's branch and bound picks it); None (and ``v`` marked in
    ``dead``, when given) if there is none. ``offsets`` are the ring offsets tried round the
    policy's point when the rings are tried (no floor, or ``"best"``).

    After the policy's rules and points come connections to the nearest front vertices across
    the region (rule 0 onto a vertex, rule 3 onto an edge), which close strips and gaps where
    fronts meet, then rings of points around the prediction (compiled:
    :func:`freemesh.extraction.candidate_kernels.vertex_candidates`).
    """
    s, frame = observe(front, v, cfg, sizes)
    order, point = rule_order(policy, s)
    # With a quality floor (the first pass) only the policy's own proposals and the connections
    # are tried: the wider rings are for when nothing else will do.
    full = floor <= 0.0 or cfg.choose == "best"
    k, i = v
    lp = front.loops[k]
    quads, info, rewards = _buffers(len(offsets))
    best_only = cfg.choose == "best" and not banned
    stop = floor if (cfg.choose == "first" and not banned) or best_only else np.inf
    # The size the candidates are weighed against: the boundary's there, or eq. 13's unit.
    target = sizes(frame.origin[0], frame.origin[1]) if sizes is not None else frame.scale
    count = candidate_kernels.vertex_candidates(
        front.nodes,
        lp.pts,
        lp.ids,
        lp.angles,
        i,
        order,
        point,
        np.array([frame.origin[0], frame.origin[1], frame.cos, frame.sin, frame.scale]),
        offsets[1:],
        full,
        stop,
        _tolerance_array(cfg.tolerances),
        quads,
        info,
        rewards,
        best_only,
        target,
        cfg.size_weight,
        front.incident,
        front.regular,
        cfg.valence_weight,
        cfg.front_size_weight,
    )
    stats.checks += count
    if cfg.choose == "best" and not banned:
        # The kernel's winner (eq. 18 times the size factor) is the one valid candidate left.
        won = np.flatnonzero(info[:count, 3] == 0)
        c = int(won[0]) if len(won) else -1
        best = _candidate(front, v, quads[c], info[c]) if c >= 0 else None
        if best is None and dead is not None:
            dead.mark(front, v, floor <= 0.0, frame.scale, point)
        observe_choice(stats, best, s, frame)
        # "First choice" here: the best is the policy's own proposal.
        return best, best is not None and c == 0
    best, best_r = None, -1.0
    for c in range(count):
        if info[c, 3] != 0:
            continue
        cand = _candidate(front, v, quads[c], info[c])
        if banned and rules.choice_key(front, cand) in banned:
            continue
        r = float(rewards[c])
        if cfg.choose == "first" and r >= floor:
            observe_choice(stats, cand, s, frame)
            return cand, c == 0
        if r >= floor and r > best_r:
            best, best_r = cand, r
    if best is None and dead is not None:
        dead.mark(front, v, floor <= 0.0, frame.scale, point)
    observe_choice(stats, best, s, frame)
    return best, False


#: The corner of each rule's quad that is its output point (:mod:`freemesh.extraction.rules`):
#: ``P`` of rules 0 and 3, ``P_r2`` of rule 1, ``P_l2`` of rule 2 (as experience extraction).
OUTPUT_CORNER = {Rule.ADD_VERTEX: 3, Rule.CLOSE_RIGHT: 3, Rule.CLOSE_LEFT: 0, Rule.ADD_TWO: 2}


def observe_choice(stats, cand: Candidate | None, s: np.ndarray, frame) -> None:
    """Keep what the policy saw and what it should have proposed, when the mesher records
    its choices (``stats.choices``); the mesher files it if ``cand`` is the one cut."""
    if cand is None or getattr(stats, "choices", None) is None:
        return
    point = frame.to_local(cand.quad[OUTPUT_CORNER[cand.rule]])
    quality = float(quad_quality(cand.quad))
    stats.observed = (cand, np.asarray(s, dtype=np.float64).copy(), int(cand.rule), point, quality)


def observe(front: Front, v: Vertex, cfg, sizes: SizeField | None):
    """``S_t`` at ``v`` and the frame the policy's point is read in: eq. 13's, its unit pulled
    towards the size field by ``cfg.size_pull``."""
    s, frame = state.observe(front, v)
    if sizes is None or cfg.size_pull == 0.0:
        return s, frame
    h = sizes(frame.origin[0], frame.origin[1])
    return s, replace(frame, scale=pulled_unit(frame.scale, h, cfg.size_pull))


def rule_order(policy, state_: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The policy's rule order as an int array and its local point (float64)."""
    if hasattr(policy, "rule_order"):
        return policy.rule_order(state_)
    ranking, point = policy.rule_ranking(state_)
    return np.asarray([int(r) for r in ranking], dtype=np.int64), np.asarray(point, float)


_SCRATCH = threading.local()


def _buffers(n_offsets: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scratch arrays for :func:`freemesh.extraction.candidate_kernels.vertex_candidates`, one
    set per thread (reused: a candidate that is kept is copied out first)."""
    cache = _SCRATCH.__dict__.setdefault("by_size", {})
    if n_offsets not in cache:
        cap = candidate_kernels.candidate_capacity(n_offsets - 1)
        info = np.empty((cap, 4), dtype=np.int64)
        cache[n_offsets] = (np.empty((cap, 4, 2)), info, np.empty(cap))
    return cache[n_offsets]


@functools.lru_cache(maxsize=32)
def _tolerance_array(tol: Tolerances) -> np.ndarray:
    return np.array(
        [
            tol.min_corner_sine,
            tol.min_area_ratio,
            tol.min_area,
            math.radians(tol.min_junction_deg),
            tol.min_gap,
            tol.snap,
        ]
    )


def _candidate(front: Front, v: Vertex, quad: np.ndarray, info: np.ndarray) -> Candidate:
    """The :class:`Candidate` of one kernel result (``info = [rule, node, node, code]``)."""
    rule = Rule(int(info[0]))
    before, after = rules.CHAIN[rule]
    lp = front.loops[v[0]]
    n = len(lp)
    length = before + after + 1
    size = sum(
        math.hypot(*(lp.pts[(v[1] - before + j + 1) % n] - lp.pts[(v[1] - before + j) % n]))
        for j in range(length - 1)
    ) / (length - 1)
    others = tuple(int(o) if o >= 0 else None for o in info[1 : 1 + 4 - length])
    return Candidate(rule, v, before, after, others, quad.copy(), size)
