"""The front: the moving boundary of the region that is still to be meshed.

A :class:`Front` owns a growing node array and a list of *loops*. A loop is an array of node ids
walked counter-clockwise, so the unmeshed region lies to the left of every edge (conventions of
:mod:`freemesh.geom.planar`). Holes are bridged to the outer ring by a cut line that the loop walks
twice (the paper's limitation section, Fig. 31), so a domain with holes starts as one loop; a loop
may therefore visit a node twice — at the ends and along a cut line. When an element touches the
front away from its own chain, the region splits and the front holds several loops.

Vertices are addressed by *(loop index, position in loop)*, never by node id alone, because a
node visited twice has two different corners. ``P_l1``/``P_r1`` are the previous/next vertices
along the loop (``P_r1`` is the first neighbour counter-clockwise, eq. 13).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from freemesh.extraction import kernels, validity_kernels
from freemesh.geom import planar
from freemesh.geom.domain import Domain

Vertex = tuple[int, int]  # (loop index, position in loop)

#: How many cuts :meth:`Front.undo` can take back.
UNDO_DEPTH = 64


def _finite(angles: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``idx`` without the skipped vertices (their angle set to infinity)."""
    return idx[np.isfinite(angles[idx])] if len(idx) else idx


def _flags(skip: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """``skip[ids]`` with ids beyond the flags' length unflagged."""
    if len(ids) and ids.max() < len(skip):
        return skip[ids]
    out = np.zeros(len(ids), dtype=bool)
    inside = ids < len(skip)
    out[inside] = skip[ids[inside]]
    return out


class Loop:
    """One closed loop of node ids with its points, and its angles computed when first asked.

    Loops are immutable: a cut builds new loops. ``pts[i]`` is the position of vertex ``i``;
    edge ``i`` runs ``pts[i] -> pts[i + 1]`` (:mod:`freemesh.extraction.kernels` works on these
    arrays).
    """

    __slots__ = ("_angles", "ids", "no_closure", "pts")

    def __init__(self, ids: np.ndarray, nodes: np.ndarray) -> None:
        self.ids = np.asarray(ids, dtype=np.int64)
        self.ids.setflags(write=False)
        self.pts = np.ascontiguousarray(nodes[self.ids])
        self._angles: np.ndarray | None = None
        #: The tolerances under which this loop was found not to close by a small-loop template
        #: (:func:`freemesh.extraction.closures.small_loop_closure`), None before.
        self.no_closure = None

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def angles(self) -> np.ndarray:
        """Interior angles in radians at every vertex (compiled, cached)."""
        if self._angles is None:
            self._angles = kernels.loop_angles(self.pts)
        return self._angles

    @property
    def area(self) -> float:
        return planar.signed_area(self.pts)


@dataclass
class Front:
    """Nodes, loops and the elements cut off so far.

    ``elements`` holds CCW quads as 4-tuples of node ids. The node array grows by doubling;
    :attr:`nodes` is a read-only view of the nodes in use.
    """

    _nodes: np.ndarray
    n_nodes: int
    loops: list[Loop]
    elements: list[tuple[int, int, int, int]] = field(default_factory=list)
    n_boundary_nodes: int = 0
    #: The last cuts, newest last, for :meth:`undo`: (loop index, old loop, loops made, nodes
    #: added). Bounded, because every entry holds a whole loop.
    history: deque = field(default_factory=lambda: deque(maxlen=UNDO_DEPTH))
    #: Every loop's angles and ids end to end, and where each loop starts, as of the loops
    #: in ``_joined_loops`` (:meth:`joined`).
    _joined_loops: list = field(default_factory=list, repr=False, compare=False)
    _joined: tuple = field(default=(), repr=False, compare=False)
    #: Per node: elements incident so far, and how many a regular node has (4 inside; at a
    #: boundary node ``max(1, round(angle / 90°))`` of the domain's angle there): what the
    #: mesher's valence term (:func:`freemesh.extraction.candidate_kernels.valence_factor`)
    #: reads. Kept by :meth:`cut`, :meth:`undo`, :meth:`absorb` and :meth:`add_elements`.
    incident: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)
    regular: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)

    def __post_init__(self) -> None:
        cap = len(self._nodes)
        if len(self.regular) < cap:
            regular = np.full(cap, 4, dtype=np.int64)
            regular[: len(self.regular)] = self.regular
            self.regular = regular
        self.incident = np.zeros(cap, dtype=np.int64)
        if self.elements:
            np.add.at(self.incident, np.asarray(self.elements, dtype=np.int64).reshape(-1), 1)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_rings(cls, rings: list[np.ndarray], bridge: bool = True) -> Front:
        """A front from an outer CCW ring and CW holes; holes are bridged into one loop."""
        nodes = np.concatenate(rings, axis=0).astype(np.float64)
        ids: list[np.ndarray] = []
        start = 0
        for r in rings:
            ids.append(np.arange(start, start + len(r)))
            start += len(r)
        regular = np.concatenate(
            [np.maximum(1, np.floor(kernels.loop_angles(r) / (0.5 * math.pi) + 0.5)) for r in rings]
        ).astype(np.int64)
        front = cls(
            _nodes=nodes.copy(),
            n_nodes=len(nodes),
            loops=[],
            n_boundary_nodes=len(nodes),
            regular=regular,
        )
        if bridge and len(ids) > 1:
            merged = bridge_holes(front, ids[0], ids[1:])
            front.loops = [Loop(merged, front._nodes)]
        else:
            front.loops = [Loop(i, front._nodes) for i in ids]
        return front

    @classmethod
    def from_domain(cls, domain: Domain, bridge: bool = True) -> Front:
        return cls.from_rings(list(domain.rings), bridge=bridge)

    def copy(self) -> Front:
        new = Front(
            _nodes=self._nodes.copy(),
            n_nodes=self.n_nodes,
            loops=[],
            elements=list(self.elements),
            n_boundary_nodes=self.n_boundary_nodes,
            regular=self.regular.copy(),
        )
        # The copy starts without history: undo does not reach past it.
        new.loops = [Loop(lp.ids, new._nodes) for lp in self.loops]
        return new

    # ------------------------------------------------------------------ nodes

    @property
    def nodes(self) -> np.ndarray:
        view = self._nodes[: self.n_nodes]
        view.flags.writeable = False
        return view

    def add_node(self, p: np.ndarray) -> int:
        if self.n_nodes == len(self._nodes):
            grown = np.empty((max(16, 2 * len(self._nodes)), 2))
            grown[: self.n_nodes] = self._nodes[: self.n_nodes]
            self._nodes = grown
            extra = len(grown) - len(self.incident)
            self.incident = np.concatenate([self.incident, np.zeros(extra, np.int64)])
            self.regular = np.concatenate([self.regular, np.full(extra, 4, np.int64)])
        self._nodes[self.n_nodes] = p
        self.n_nodes += 1
        return self.n_nodes - 1

    def node(self, node_id: int) -> np.ndarray:
        return self._nodes[node_id]

    # ------------------------------------------------------------------ queries

    @property
    def done(self) -> bool:
        return not self.loops

    def n_front_vertices(self) -> int:
        return sum(len(lp) for lp in self.loops)

    def area(self) -> float:
        """Area of the region still to be meshed."""
        return sum(lp.area for lp in self.loops)

    def elements_area(self) -> float:
        if not self.elements:
            return 0.0
        q = self._nodes[np.asarray(self.elements)]
        return float(planar.polygon_areas(q).sum())

    def reference_vertex(
        self, exclude: set[Vertex] | frozenset[Vertex] = frozenset(), loop: int | None = None
    ) -> Vertex:
        """The vertex with the least interior angle (the paper's reference point ``P_0``).

        ``exclude`` lists vertices already tried at this step, so the mesher can fall back to the
        next reference point; ``loop`` restricts the choice to one loop. Ties go to the lower
        (loop, position).
        """
        best: Vertex | None = None
        best_angle = math.inf
        for k, lp in enumerate(self.loops):
            if loop is not None and k != loop:
                continue
            ang = lp.angles
            if exclude:
                ang = ang.copy()
                for ek, ep in exclude:
                    if ek == k:
                        ang[ep] = math.inf
            i = int(np.argmin(ang))
            if ang[i] < best_angle:
                best, best_angle = (k, i), float(ang[i])
        if best is None:
            raise ValueError("no front vertex left to choose from")
        return best

    def lowest_vertices(
        self, k: int, loop: int | None = None, skip: np.ndarray | None = None
    ) -> list[Vertex]:
        """The ``k`` vertices of least interior angle, in the order :meth:`reference_vertex`
        would give them one by one (ties to the lower loop, then position); ``loop`` restricts
        them to one loop; ``skip`` (a flag per node id) passes over the vertices at its nodes."""
        if loop is None and len(self.loops) == 1:
            loop = 0
        if loop is not None:
            angles = self._skipped(self.loops[loop], skip)
            return [(loop, i) for i in _finite(angles, kernels.lowest(angles, k)).tolist()]
        angles, ids, starts = self.joined()
        if skip is not None:
            flags = _flags(skip, ids)
            if flags.any():
                angles = np.where(flags, np.inf, angles)
        idx = _finite(angles, kernels.lowest(angles, k))
        js = np.searchsorted(starts, idx, side="right") - 1
        return list(zip(js.tolist(), (idx - starts[js]).tolist(), strict=True))

    def joined(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every loop's angles and node ids end to end, and the loops' starts in them (one more
        than there are loops). Loops are immutable, so from one call to the next only the run
        of loops that are not the same objects is joined anew (a cut replaces one loop): the
        cost is a copy, not a pass over every loop."""
        old, new = self._joined_loops, self.loops
        if not self._joined:
            a, b = 0, 0
        else:
            a, limit = 0, min(len(old), len(new))
            while a < limit and old[a] is new[a]:
                a += 1
            b, limit = 0, limit - a
            while b < limit and old[-1 - b] is new[-1 - b]:
                b += 1
            if a == len(old) == len(new):
                return self._joined
        mid = new[a : len(new) - b]
        if self._joined:
            angles, ids, starts = self._joined
            s0, s1 = int(starts[a]), int(starts[len(old) - b])
            lengths = np.array([len(lp.ids) for lp in mid], dtype=np.int64)
            shift = s0 + int(lengths.sum()) - s1
            angles = np.concatenate([angles[:s0], *[lp.angles for lp in mid], angles[s1:]])
            ids = np.concatenate([ids[:s0], *[lp.ids for lp in mid], ids[s1:]])
            starts = np.concatenate(
                [starts[: a + 1], s0 + np.cumsum(lengths), starts[len(old) - b + 1 :] + shift]
            )
        else:
            angles = np.concatenate([lp.angles for lp in new]) if new else np.empty(0)
            ids = np.concatenate([lp.ids for lp in new]) if new else np.empty(0, np.int64)
            starts = np.cumsum([0] + [len(lp.ids) for lp in new]).astype(np.int64)
        self._joined_loops = list(new)
        self._joined = (angles, ids, starts)
        return self._joined

    @staticmethod
    def _skipped(lp: Loop, skip: np.ndarray | None) -> np.ndarray:
        if skip is None:
            return lp.angles
        flags = _flags(skip, lp.ids)
        return np.where(flags, np.inf, lp.angles) if flags.any() else lp.angles

    def angle(self, v: Vertex) -> float:
        return float(self.loops[v[0]].angles[v[1]])

    def neighbours(self, v: Vertex, n: int = 2) -> np.ndarray:
        """Node ids ``[P_ln, ..., P_l1, P_0, P_r1, ..., P_rn]`` around vertex ``v``."""
        lp = self.loops[v[0]]
        pos = (v[1] + np.arange(-n, n + 1)) % len(lp)
        return lp.ids[pos]

    def fan_points(self, v: Vertex, radius: float = 3.0, n_sectors: int = 3) -> np.ndarray:
        """The fan points ``P_theta1..3`` at ``P_0`` (Fig. 9, :mod:`freemesh.extraction.fan`):
        vertices of the same loop other than ``P_l2 .. P_r2``, within ``radius * |P_0 P_r1|``.
        Shape ``(n_sectors, 2)``."""
        lp = self.loops[v[0]]
        return kernels.fan_points(lp.pts, v[1], float(lp.angles[v[1]]), radius, n_sectors)

    # ------------------------------------------------------------------ update

    def cut(
        self,
        v: Vertex,
        chain_before: int,
        chain_after: int,
        others: list[int | np.ndarray],
    ) -> int:
        """Cut one quad off the front and return its index in :attr:`elements`.

        The quad's *chain* is the run of consecutive loop vertices from ``chain_before`` vertices
        before ``v`` to ``chain_after`` after it; ``others`` are its remaining corners in element
        (CCW) order after the chain, each a new point (array) or the node id of a vertex
        elsewhere on the same loop, whose visit splits the region in two. Validity is the
        caller's business (:mod:`freemesh.extraction.rules`); this only does the bookkeeping.
        """
        k = v[0]
        length = chain_before + chain_after + 1
        if length + len(others) != 4 or length > len(self.loops[k]):
            raise ValueError("a quad needs four corners drawn from the chain and the others")
        chain = self.chain_ids(v, chain_before, chain_after)
        other_ids = [
            int(o) if isinstance(o, int | np.integer) else self.add_node(np.asarray(o, float))
            for o in others
        ]
        existing = [isinstance(o, int | np.integer) for o in others]
        self.elements.append((*chain, *other_ids))
        self.incident[list(self.elements[-1])] += 1
        new_loops = self.remaining_loops(v, chain_before, chain_after, other_ids, existing)
        old = self.loops[k]
        self.history.append((k, old, len(new_loops), existing.count(False)))
        loops = [Loop(ids, self._nodes) for ids in new_loops]
        if len(loops) == 1 and not any(existing) and old._angles is not None:
            # No split: the loop is the old one from the chain's last vertex round to its first,
            # then the new corners; only the ends of that run and the new corners turn anew.
            first = (v[1] - chain_before + length - 1) % len(old)
            loops[0]._angles = kernels.spliced_angles(
                loops[0].pts, old._angles, first, len(old) - length + 2
            )
        self.loops[k : k + 1] = loops
        return len(self.elements) - 1

    def absorb(self, element: int) -> bool:
        """Give an element back to the region next to it (local remeshing); True if done.

        The element's edges along one loop — one contiguous run, walked backwards there — are
        replaced by its other edges, so the loop grows by the element. Refused (False) when the
        element does not touch a loop by edges, touches one in several places, or its other
        corners are on that loop already (the loop would pinch). Undo history is cleared: the
        list of elements changes in the middle.
        """
        quad = self.elements[element]
        reverse = {(quad[(j + 1) % 4], quad[j]): j for j in range(4)}
        for k, lp in enumerate(self.loops):
            ids = lp.ids.tolist()
            n = len(ids)
            hits = [i for i in range(n) if (ids[i], ids[(i + 1) % n]) in reverse]
            if not hits:
                continue
            m = len(hits)
            first = next((i for i in hits if (i - 1) % n not in hits), None)
            if first is None or m == 4 or any((first + t) % n not in hits for t in range(m)):
                return False
            start, end = ids[first], ids[(first + m) % n]
            # From ``start`` to ``end`` the other way round the element: its CCW order.
            j = quad.index(start)
            path = []
            while quad[j] != end:
                j = (j + 1) % 4
                path.append(quad[j])
            inner = path[:-1]
            if any(v in ids for v in inner):
                return False
            rest = [ids[(first + m + t) % n] for t in range(n - m + 1)]  # end ... start
            self.loops[k] = Loop(np.asarray(rest + inner, dtype=np.int64), self._nodes)
            self.incident[list(quad)] -= 1
            del self.elements[element]
            self.history.clear()
            return True
        return False

    def can_undo(self) -> bool:
        return bool(self.history)

    def undo(self) -> tuple[int, int, int, int]:
        """Take back the last cut (up to :data:`UNDO_DEPTH` of them); returns its element."""
        k, old, made, fresh = self.history.pop()
        if not isinstance(old, Loop):  # made when needed (freemesh.extraction.step_loop)
            old = old(self._nodes)
        self.loops[k : k + made] = [old]
        self.n_nodes -= fresh
        quad = self.elements.pop()
        self.incident[list(quad)] -= 1
        return quad

    def add_elements(self, quads: list[tuple[int, int, int, int]]) -> None:
        """Append finished quads (a closure's or quadrangulation's); loops are the caller's."""
        self.elements.extend(quads)
        if quads:
            np.add.at(self.incident, np.asarray(quads, dtype=np.int64).reshape(-1), 1)

    def chain_ids(self, v: Vertex, chain_before: int, chain_after: int) -> list[int]:
        k, i = v
        lp = self.loops[k]
        n = len(lp)
        return [
            int(lp.ids[(i - chain_before + j) % n]) for j in range(chain_before + chain_after + 1)
        ]

    def remaining_loops(
        self,
        v: Vertex,
        chain_before: int,
        chain_after: int,
        other_ids: list[int],
        existing: list[bool],
    ) -> list[np.ndarray]:
        """The loops (as id arrays) that a cut would leave, without making it.

        The boundary of what remains runs from the chain's last vertex round the rest of the loop
        to its first, then back along the quad's other corners; it splits in two wherever one of
        those corners is an existing vertex of the loop. Loops of two vertices (an edge walked
        there and back, shared with the quad) are dropped.
        """
        k, i = v
        lp = self.loops[k]
        start = (i - chain_before) % len(lp)
        flat, lengths = validity_kernels.remaining_loops(
            lp.ids,
            start,
            chain_before + chain_after + 1,
            np.asarray(other_ids, dtype=np.int64),
            np.asarray(existing, dtype=np.bool_),
        )
        return np.split(flat, np.cumsum(lengths)[:-1]) if len(lengths) else []


# ------------------------------------------------------------------------------------ holes


def bridge_holes(front: Front, outer: np.ndarray, holes: list[np.ndarray]) -> np.ndarray:
    """Join every hole to the outer loop by a cut line and return the single merged loop.

    For each hole the shortest admissible bridge between a vertex of the current loop and a vertex
    of the hole is chosen; admissible means it crosses no boundary, leaves each end through the
    domain side, keeps a clearance from other vertices and does not leave a very sharp corner at
    either end. The hole with the shortest bridge is merged first, so later holes may bridge to
    earlier ones. The bridge is subdivided into segments about as long as the boundary segments
    at its ends; the new nodes are added to the front, and the loop walks the bridge twice.
    """
    loop = np.asarray(outer, dtype=np.int64)
    remaining = [np.asarray(h, dtype=np.int64) for h in holes]
    nodes = front._nodes
    while remaining:
        best = None
        for hk, hole in enumerate(remaining):
            others = [h for m, h in enumerate(remaining) if m != hk]
            found = _best_bridge(nodes, loop, hole, others)
            if found is not None and (best is None or found[0] < best[0]):
                best = (*found, hk)
        if best is None:
            raise ValueError("no admissible cut line joins a hole to the boundary")
        _, i, j, hk = best
        hole = remaining.pop(hk)
        u, h = int(loop[i]), int(hole[j])
        pu, ph = front._nodes[u].copy(), front._nodes[h].copy()
        size = 0.5 * (_local_size(front._nodes, loop, i) + _local_size(front._nodes, hole, j))
        n_seg = max(1, round(float(np.linalg.norm(ph - pu)) / size))
        mids = [front.add_node(pu + (ph - pu) * (t / n_seg)) for t in range(1, n_seg)]
        nodes = front._nodes
        hole_walk = np.concatenate([hole[j:], hole[: j + 1]])
        loop = np.concatenate(
            [loop[: i + 1], mids, hole_walk, mids[::-1], [u], loop[i + 1 :]]
        ).astype(np.int64)
    return loop


def _local_size(nodes: np.ndarray, ring: np.ndarray, i: int) -> float:
    n = len(ring)
    p = nodes[ring[i]]
    return 0.5 * float(
        np.linalg.norm(nodes[ring[(i + 1) % n]] - p) + np.linalg.norm(nodes[ring[i - 1]] - p)
    )


def _best_bridge(
    nodes: np.ndarray, loop: np.ndarray, hole: np.ndarray, others: list[np.ndarray]
) -> tuple[float, int, int] | None:
    lp = nodes[loop]
    hp = nodes[hole]
    seg_a = np.concatenate([lp, hp, *[nodes[o] for o in others]])
    seg_b = np.concatenate(
        [np.roll(lp, -1, 0), np.roll(hp, -1, 0), *[np.roll(nodes[o], -1, 0) for o in others]]
    )
    seg_ids_a = np.concatenate([loop, hole, *others])
    seg_ids_b = np.concatenate(
        [np.roll(loop, -1), np.roll(hole, -1), *[np.roll(o, -1) for o in others]]
    )
    ang_l = planar.interior_angles(lp)
    ang_h = planar.interior_angles(hp)
    d = np.linalg.norm(lp[:, None, :] - hp[None, :, :], axis=2)
    order = np.argsort(d, axis=None, kind="stable")
    fallback = None
    for flat in order[: min(len(order), 4000)]:
        i, j = divmod(int(flat), len(hole))
        u, h = loop[i], hole[j]
        pu, ph = lp[i], hp[j]
        # Leaves each end through the domain side of its corner.
        split_u = _split_angle(lp, i, ph - pu)
        split_h = _split_angle(hp, j, pu - ph)
        if split_u is None or split_h is None:
            continue
        near = (seg_ids_a != u) & (seg_ids_b != u) & (seg_ids_a != h) & (seg_ids_b != h)
        if planar.segments_cross(pu, ph, seg_a[near], seg_b[near]).any():
            continue
        size = 0.5 * (_local_size(nodes, loop, i) + _local_size(nodes, hole, j))
        clear = planar.point_segment_distance(seg_a[near], pu, ph)
        balanced = (
            min(split_u, ang_l[i] - split_u) >= 0.25 * ang_l[i]
            and min(split_h, ang_h[j] - split_h) >= 0.25 * ang_h[j]
        )
        if (clear.size == 0 or clear.min() >= 0.3 * size) and balanced:
            return float(d[i, j]), i, j
        if fallback is None:
            fallback = (float(d[i, j]), i, j)
    return fallback


def _split_angle(ring_pts: np.ndarray, i: int, direction: np.ndarray) -> float | None:
    """CCW angle from the edge to the next vertex to ``direction``, if inside the corner."""
    n = len(ring_pts)
    a = ring_pts[(i + 1) % n] - ring_pts[i]
    width = float(planar.interior_angles(ring_pts[[i - 1, i, (i + 1) % n]])[1])
    phi = math.atan2(a[0] * direction[1] - a[1] * direction[0], float(a @ direction))
    if phi < 0:
        phi += planar.TWO_PI
    if 0.0 < phi < width:
        return phi
    return None
