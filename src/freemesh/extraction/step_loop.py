"""The Python side of the compiled step loop (:mod:`freemesh.extraction.step_kernels`): a
``Front``, the dead ends and the mesher's counters loaded into a :class:`StepState`, the
compiled steps run, and their cuts written back (loops, elements, undo history, the candidates
the backtracking bans are keyed by), so that the Python loop of
:func:`freemesh.extraction.mesher.extract_all` carries on as if it had made them itself.
"""

from __future__ import annotations

import math

import numpy as np

from freemesh.extraction import step_kernels as sk
from freemesh.extraction import step_state as ss
from freemesh.extraction.candidate_kernels import candidate_capacity
from freemesh.extraction.dead_ends import DeadEnds
from freemesh.extraction.front import Front, Loop
from freemesh.extraction.policy import MLPPolicy
from freemesh.extraction.rules import CHAIN, Candidate, Rule
from freemesh.extraction.vertex_search import _tolerance_array


def usable(policy, cfg) -> bool:
    """Whether the compiled steps make the same choices as the Python ones for these settings:
    an MLP policy, the ``full`` fallback, ``choose: best``, least angle anywhere."""
    return (
        isinstance(policy, MLPPolicy)
        and cfg.fallback == "full"
        and cfg.choose == "best"
        and not cfg.smallest_loop_first
    )


class StepLoop:
    """The settings of one meshing pass, and :meth:`run` to make its ordinary steps."""

    def __init__(self, policy: MLPPolicy, cfg, sizes, offsets: tuple, bounds: tuple):
        best, wide = offsets
        #: The step bound and the relaxed tolerances of the pass.
        self.max_steps, relaxed = bounds
        self.rtol = _tolerance_array(relaxed)
        self.state: ss.StepState | None = None
        self.tol = _tolerance_array(cfg.tolerances)
        self.tolerances = cfg.tolerances
        self.fp = np.array(
            [
                cfg.quality_floor, cfg.size_pull, cfg.size_weight, cfg.valence_weight,
                cfg.front_size_weight, 1.0 if sizes is not None else 0.0,
            ]
        )  # fmt: skip
        self.ip = (cfg.vertices_per_step, cfg.search_vertices)
        self.offsets = (np.ascontiguousarray(best[1:]), np.ascontiguousarray(wide[1:]))
        head = 0 if policy.head == "classify" else 1
        self.policy = (
            policy._params,
            policy._sizes,
            np.asarray(policy.mean, dtype=np.float64),
            np.asarray(policy.std, dtype=np.float64),
            np.array([head, policy.n_rules], dtype=np.int64),
        )
        if sizes is not None:
            self.grid = (np.ascontiguousarray(sizes.grid, dtype=np.float64),
                         np.array([sizes.x0, sizes.y0, sizes.cell]))  # fmt: skip
        else:
            self.grid = (np.zeros((2, 2)), np.zeros(3))
        cap = candidate_capacity(max(len(best), len(wide)) - 1)
        self.scratch = (np.empty((cap, 4, 2)), np.empty((cap, 4), np.int64), np.empty(cap))

    def run(self, front: Front, stats, dead: DeadEnds, keys: list, state: tuple) -> int:
        """Compiled steps on ``front`` until Python is needed; why they stopped
        (:data:`freemesh.extraction.step_kernels.DONE` ..). ``state`` is ``(bans, bar,
        step_first)``: the mesher's bans, its progress bar (or None), and whether it has begun
        the first step (:func:`freemesh.extraction.step_kernels.run`). With ``FAILED`` the
        last step found no candidate (its search is spent: the fallbacks come next)."""
        bans, bar, step_first = state
        st = self._load(front, stats, dead, bans)
        why = sk.run(st, step_first)
        self._store(st, front, stats, dead, keys)
        if bar is not None:  # moved on here, not every 512 steps: a return costs a pass
            bar.update(len(front.elements) - bar.n)
        return why

    def _load(self, front: Front, stats, dead: DeadEnds, bans: dict) -> ss.StepState:
        cnt = np.zeros(ss.N_COUNTERS, dtype=np.int64)
        cnt[ss.N_NODES], cnt[ss.STEPS], cnt[ss.CHECKS] = front.n_nodes, stats.steps, stats.checks
        cnt[ss.FIRST], cnt[ss.FALLBACKS], cnt[ss.N_DEAD] = (
            stats.first_choice, stats.fallbacks, len(dead._nodes),
        )  # fmt: skip
        cnt[ss.RELAXED] = stats.relaxed
        ip = np.array(
            [*self.ip, stats.budget, self.max_steps, False, len(front.elements)],
            dtype=np.int64,
        )
        tol = self.tolerances
        noclose = np.array(
            [lp.no_closure is tol or lp.no_closure == tol for lp in front.loops], dtype=np.bool_
        )
        if self.state is None:
            self.state = self._new(front)
        angles, ids, starts = front.joined()
        where = np.ascontiguousarray(dead._where, dtype=np.float64).reshape(-1, 3)
        ss.reload(
            self.state,
            (angles, ids, starts, noclose),
            (front._nodes, front.incident, front.regular),
            (cnt, ip, np.array(sorted(bans), dtype=np.int64)),
            (dead.floor, dead.full, np.ascontiguousarray(dead._nodes, np.int64), where),
        )
        return self.state

    def _new(self, front: Front) -> ss.StepState:
        return ss.new_state(
            (front._nodes, front.incident, front.regular),
            (self.fp, self.tol, self.rtol, *self.offsets),
            self.policy,
            self.grid,
            self.scratch,
        )

    def _store(self, st: ss.StepState, front: Front, stats, dead: DeadEnds, keys: list) -> None:
        cnt, nodes, incident, regular, el, rec, rquads, _, noclose, *flags = ss.results(st)
        stats.steps, stats.checks = int(cnt[ss.STEPS]), int(cnt[ss.CHECKS])
        stats.relaxed = int(cnt[ss.RELAXED])
        stats.first_choice, stats.fallbacks = int(cnt[ss.FIRST]), int(cnt[ss.FALLBACKS])
        for r in range(len(Rule)):
            stats.rule_counts[r] += int(cnt[ss.R0 + r])
        n_dead = int(cnt[ss.N_DEAD])
        dead.floor, dead.full = flags[0], flags[1]
        dead._nodes, dead._where = flags[2][:n_dead].copy(), flags[3][:n_dead].copy()
        made = int(cnt[ss.N_NEW])
        if made == 0:
            _closed(front.loops, noclose, self.tolerances)
            return
        front._nodes, front.n_nodes = nodes, int(cnt[ss.N_NODES])
        front.incident, front.regular = incident, regular
        old = front.loops
        self._history(st, front, old)
        ids, angles, starts, origin = ss.joined(st)
        front.loops = [
            old[o] if o >= 0 else _loop(front, ids[starts[j] : starts[j + 1]], angles, starts, j)
            for j, o in enumerate(origin.tolist())
        ]
        _closed(front.loops, noclose, self.tolerances)
        front.elements.extend(map(tuple, el[:made].tolist()))
        recs, quads = rec[:made].tolist(), rquads[:made].copy()
        keys.extend(CompiledCut(r, q) for r, q in zip(recs, quads, strict=True))

    @staticmethod
    def _history(st, front: Front, old: list[Loop]) -> None:
        """The undo entries of the compiled cuts (the last ``HISTORY``), oldest first; a loop
        made in compiled code is made a :class:`Loop` only if a cut is undone."""
        meta, ids, angles, starts = ss.history(st)
        for t, (k, made, fresh, o) in enumerate(meta.tolist()):
            lp = old[o] if o >= 0 else _OldLoop(ids, angles, starts[t], starts[t + 1])
            front.history.append((k, lp, made, fresh))


class _OldLoop:
    """A loop of the undo history, made (:meth:`Front.undo` calls it) when it is needed."""

    __slots__ = ("angles", "ids", "span")

    def __init__(self, ids: np.ndarray, angles: np.ndarray, a: int, b: int) -> None:
        self.ids, self.angles, self.span = ids, angles, (a, b)

    def __call__(self, nodes: np.ndarray) -> Loop:
        a, b = self.span
        lp = Loop(self.ids[a:b], nodes)
        lp._angles = self.angles[a:b]
        return lp


def _closed(loops: list[Loop], noclose: np.ndarray, tol) -> None:
    """The loops found not to close by a small-loop template remembered as such."""
    for j in np.flatnonzero(noclose).tolist():
        loops[j].no_closure = tol


def _loop(front: Front, ids: np.ndarray, angles: np.ndarray, starts: np.ndarray, j: int) -> Loop:
    lp = Loop(ids, front._nodes)
    lp._angles = angles[starts[j] : starts[j + 1]]
    return lp


class CompiledCut:
    """What :func:`freemesh.extraction.mesher.extract_all` keeps per element of a compiled
    cut: its candidate, made (:meth:`candidate`) only when a backtrack bans it."""

    __slots__ = ("quad", "rec")

    def __init__(self, rec: list[int], quad: np.ndarray) -> None:
        self.rec, self.quad = rec, quad

    def candidate(self) -> Candidate:
        """The :class:`Candidate` (as ``vertex_search._candidate`` makes it)."""
        k, i, r, o0, o1 = self.rec
        rule = Rule(r)
        before, after = CHAIN[rule]
        length = before + after + 1
        quad = self.quad
        size = sum(math.hypot(*(quad[j + 1] - quad[j])) for j in range(length - 1)) / (
            length - 1
        )
        others = tuple(int(o) if o >= 0 else None for o in (o0, o1)[: 4 - length])
        return Candidate(rule, (k, i), before, after, others, quad, size)
