"""The state of the compiled step loop (:mod:`freemesh.extraction.step_kernels`): one
:class:`StepState`, a numba StructRef, made once per meshing pass (:func:`new_state`) and
loaded from and read back to the Python side (:func:`reload`, :func:`joined`, :func:`results`,
:func:`history`; :mod:`freemesh.extraction.step_loop` calls them).

It holds the front as typed lists of loop arrays (ids, points, angles; the Python loop each
came from, ``-1`` for a new one; whether it is known not to close), the node array with its
capacity, the counters (slots below), the settings, the policy and the size field, the cuts
made (their elements and candidates), the last :data:`HISTORY` old loops for undo, and the
dead ends.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba.core import types
from numba.experimental import structref

from freemesh.geom.compiled import kernel

#: Slots of ``cnt``.
N_NODES, STEPS, CHECKS, FIRST, FALLBACKS, R0, N_NEW, N_DEAD, N_CUTS = 0, 1, 2, 3, 4, 5, 9, 10, 11
RELAXED = 12
N_COUNTERS = 13
#: Slots of ``ip``: vertices per step, search vertices, check budget, step bound, progress bar.
VPS, SEARCH, BUDGET, MAX_STEPS, HAS_BAR, N_ELEMENTS = range(6)
#: Slots of ``fp``: quality floor, size pull, size / valence / front size weights, size field.
FLOOR, PULL, SIZE_W, VALENCE_W, FRONT_W, HAS_SIZES = range(6)
#: Old loops kept for undo (:data:`freemesh.extraction.front.UNDO_DEPTH`).
HISTORY = 64

@structref.register
class StepStateType(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class StepState(structref.StructRefProxy):
    """The front and settings of :func:`run` (module docstring); fields :data:`FIELDS`."""


FIELDS = (
    # the front
    "nodes", "incident", "regular", "ids", "pts", "angles", "origin", "noclose",
    # counters and settings
    "cnt", "ip", "fp", "tol", "rtol", "bans", "best_off", "off",
    # the policy (flat layers, layer sizes, input mean and std, [head, rules]) and size field
    "params", "sizes", "mean", "std", "head", "grid", "gridp",
    # scratch of vertex_candidates
    "quads", "info", "rewards",
    # the cuts made: elements, [loop, position, rule, other 0, other 1], quads; undo history
    "el", "rec", "rquads", "h_ids", "h_angles", "h_meta",
    # dead ends
    "floor", "full", "dnodes", "dwhere",
)  # fmt: skip
structref.define_proxy(StepState, StepStateType, list(FIELDS))


_INT_ROW = types.int64[::1]
_POINTS = types.float64[:, ::1]
_FLOAT_ROW = types.float64[::1]


@kernel
def new_state(arrays, settings, policy, grid, scratch):
    """A :class:`StepState` with empty loops, cuts and dead ends, made in compiled code: the
    typed lists and the structref's constructor, built from Python, are compiled anew in every
    process (numba caches neither), about 2 s of a ``freemesh mesh``. ``arrays`` is the front's
    ``(nodes, incident, regular)``, ``settings`` ``(fp, tol, rtol, best_off, off)``, ``policy``
    ``(params, sizes, mean, std, head)``, ``grid`` the size field's ``(grid, gridp)`` and
    ``scratch`` :func:`vertex_candidates`'s ``(quads, info, rewards)``."""
    nodes, incident, regular = arrays
    fp, tol, rtol, best_off, off = settings
    params, sizes, mean, std, head = policy
    values, gridp = grid
    quads, info, rewards = scratch
    return StepState(
        nodes, incident, regular,
        nb.typed.List.empty_list(_INT_ROW), nb.typed.List.empty_list(_POINTS),
        nb.typed.List.empty_list(_FLOAT_ROW), nb.typed.List.empty_list(types.int64),
        nb.typed.List.empty_list(types.boolean),
        np.zeros(N_COUNTERS, np.int64), np.zeros(6, np.int64), fp, tol, rtol,
        np.zeros(0, np.int64), best_off, off, params, sizes, mean, std, head, values, gridp,
        quads, info, rewards,
        np.empty((0, 4), np.int64), np.empty((0, 5), np.int64), np.empty((0, 4, 2)),
        nb.typed.List.empty_list(_INT_ROW), nb.typed.List.empty_list(_FLOAT_ROW),
        np.zeros((HISTORY, 4), np.int64),
        np.zeros(0, np.bool_), np.zeros(0, np.bool_), np.zeros(0, np.int64), np.zeros((0, 3)),
    )  # fmt: skip


# ---------------------------------------------------------------------------------- loading


@kernel
def reload(st, loops, arrays, counters, dead) -> None:
    """``st`` loaded anew from the Python side: ``loops`` the front's loops as
    :meth:`Front.joined` gives them and whether each is known not to close ``(angles, ids,
    starts, noclose)``, ``arrays`` its ``(nodes, incident, regular)``, ``counters`` ``(cnt,
    ip, bans)`` and ``dead`` the dead ends ``(floor, full, nodes, where)``."""
    angles, ids, starts, noclose = loops
    st.nodes, st.incident, st.regular = arrays
    st.cnt, st.ip, st.bans = counters
    st.floor, st.full, st.dnodes, st.dwhere = dead
    while len(st.ids) > 0:
        st.ids.pop()
        st.pts.pop()
        st.angles.pop()
        st.origin.pop()
        st.noclose.pop()
    for j in range(len(starts) - 1):
        a, b = starts[j], starts[j + 1]
        lid = ids[a:b].copy()
        st.ids.append(lid)
        st.pts.append(st.nodes[lid])
        st.angles.append(angles[a:b].copy())
        st.origin.append(j)
        st.noclose.append(noclose[j])
    while len(st.h_ids) < HISTORY:
        st.h_ids.append(ids[:0].copy())
        st.h_angles.append(angles[:0].copy())


@kernel
def joined(st):
    """Every loop's ids and angles end to end, the loops' starts and where each came from."""
    m = len(st.ids)
    starts = np.zeros(m + 1, dtype=np.int64)
    origin = np.empty(m, dtype=np.int64)
    for j in range(m):
        starts[j + 1] = starts[j] + len(st.ids[j])
        origin[j] = st.origin[j]
    ids = np.empty(starts[m], dtype=np.int64)
    angles = np.empty(starts[m])
    for j in range(m):
        ids[starts[j] : starts[j + 1]] = st.ids[j]
        angles[starts[j] : starts[j + 1]] = st.angles[j]
    return ids, angles, starts, origin


@kernel
def results(st):
    """What Python reads back: ``cnt``, the node array with ``incident`` and ``regular``, the
    cuts (``el``, ``rec``, ``rquads``), the undo entries (``h_meta``) and the dead ends."""
    noclose = np.empty(len(st.noclose), dtype=np.bool_)
    for j in range(len(st.noclose)):
        noclose[j] = st.noclose[j]
    return (
        st.cnt, st.nodes, st.incident, st.regular, st.el, st.rec, st.rquads, st.h_meta,
        noclose, st.floor, st.full, st.dnodes, st.dwhere,
    )  # fmt: skip


@kernel
def history(st):
    """The undo entries of the cuts of the last :func:`run`, oldest first (the last
    :data:`HISTORY` of them): their ``[loop, loops made, nodes added, Python loop or -1]``
    rows, and their old loops' ids and angles end to end with the starts."""
    n_cuts = st.cnt[N_CUTS]
    first = max(0, n_cuts - HISTORY)
    m = n_cuts - first
    meta = np.empty((m, 4), dtype=np.int64)
    starts = np.zeros(m + 1, dtype=np.int64)
    for t in range(m):
        slot = (first + t) % HISTORY
        meta[t] = st.h_meta[slot]
        starts[t + 1] = starts[t] + len(st.h_ids[slot])
    ids = np.empty(starts[m], dtype=np.int64)
    angles = np.empty(starts[m])
    for t in range(m):
        slot = (first + t) % HISTORY
        ids[starts[t] : starts[t + 1]] = st.h_ids[slot]
        angles[starts[t] : starts[t + 1]] = st.h_angles[slot]
    return meta, ids, angles, starts


if nb.config.DISABLE_JIT:  # NUMBA_DISABLE_JIT=1: the kernels as plain Python

    class StepState:  # type: ignore[no-redef]
        def __init__(self, *fields):
            for name, value in zip(FIELDS, fields, strict=True):
                setattr(self, name, value)
