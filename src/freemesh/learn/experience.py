"""Experience extraction (paper Fig. 19, Tables 1, 2 and 5): good elements become samples.

A *sample* is one input-output pair of eq. 20: the state ``S_t`` (16 numbers, local frame of
eq. 13) and the rule type and point that reproduce an element. From a mesh, every element with
``eta_e`` above the threshold is turned into samples by enumerating the *front configurations in
which it could have been cut off*: for each subset ``S`` of its neighbours (the elements sharing
a vertex with it), the region still to mesh is taken to be the element, every element not in
``S`` and nothing else, so that the neighbours in ``S`` have "already been removed". When the
element's edges on that region's boundary form one chain, the chain decides the rule:

=========  =========================================  =============================
chain      rule (reference point ``P_0``)              output point
=========  =========================================  =============================
2 edges    0: ``P_l1, P_0, P_r1`` + new point          the fourth corner
3 edges    1 (``P_0`` = 2nd chain vertex) and           ``P_r2`` / ``P_l2`` (Fig. 19c-d)
           2 (``P_0`` = 3rd chain vertex)
1 edge     3: the two-vertex rule on ``P_0 P_r1``       the corner next to ``P_r1``
=========  =========================================  =============================

Neighbours ``P_l2 .. P_r2`` are found by walking that region's boundary; the fan points
``P_theta1..3`` are its nearest boundary vertices in the three sectors (Fig. 9), exactly as
:mod:`freemesh.extraction.fan` defines them for the mesher. A mesh qualifies only when more
than ``min_elements`` (the paper's eta = 20) of its elements pass the threshold (0.7 by default).

Elements are ``(Q, 4)`` node ids, counter-clockwise (:mod:`freemesh.geom.planar`).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd

from freemesh.extraction.fan import fan_sectors, nearest_in_sectors
from freemesh.extraction.rules import Rule
from freemesh.extraction.state import FAN_RADIUS, STATE_COLUMNS, LocalFrame
from freemesh.geom.planar import TWO_PI
from freemesh.geom.quality import element_quality

#: Columns of the sample table (Table 2) and the metadata kept with every sample.
TARGET_COLUMNS = ["type", "x", "y"]
META_COLUMNS = ["source", "element", "quality", "removed"]
COLUMNS = STATE_COLUMNS + TARGET_COLUMNS + META_COLUMNS


@dataclass(frozen=True)
class ExtractionConfig:
    threshold: float = 0.7  #: eta_e above this makes an element a source of samples
    min_elements: int = 20  #: the paper's eta: a mesh needs more good elements than this
    max_neighbours: int = 8  #: first-ring neighbours, enumerated exhaustively (2**8 subsets)
    #: For every first-ring subset, this many random subsets of the second ring (elements that
    #: touch the first ring), each element removed with probability 1/2: they change the fan
    #: points, as the rows of Table 1 do.
    second_ring_draws: int = 2
    deduplicate: bool = True  #: drop repeated (state, output) rows of the same element
    fan_radius: float = FAN_RADIUS
    #: The rules samples are made for; the paper's FNN knows rules 0-2 (rule 3, two new
    #: vertices, is FreeMesh's addition).
    rules: tuple[int, ...] = (0, 1, 2, 3)
    #: A2C episodes used at most: the qualifying ones with the most good elements (None: all).
    max_episodes: int | None = 40
    seed: int = 0


def qualifies(qualities: np.ndarray, cfg: ExtractionConfig) -> bool:
    return int(np.count_nonzero(np.asarray(qualities) > cfg.threshold)) > cfg.min_elements


def extract_samples(
    nodes: np.ndarray,
    quads: np.ndarray,
    cfg: ExtractionConfig | None = None,
    source: str = "",
    qualities: np.ndarray | None = None,
    only: np.ndarray | None = None,
    unit: Callable[[np.ndarray, float], float] | None = None,
) -> pd.DataFrame:
    """Samples from every good element of one mesh (empty when the mesh does not qualify);
    with ``only``, from the good elements among those indices (the mesh still qualifies by all
    of its elements).

    ``unit(P_0, |P_0 P_r1|)`` is the local unit the mesher that made the mesh read the policy's
    point in (its ``size_pull``, :func:`freemesh.geom.sizefield.pulled_unit`): the target point
    is expressed in it, so that the policy learns the point in the frame it will be applied in
    (the state stays in eq. 13's frame). None: eq. 13's unit, the paper's."""
    cfg = cfg or ExtractionConfig()
    nodes = np.asarray(nodes, dtype=np.float64)
    quads = np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    if qualities is None:
        qualities = element_quality(nodes[quads]) if len(quads) else np.zeros(0)
    if len(quads) == 0 or not qualifies(qualities, cfg):
        return pd.DataFrame(columns=COLUMNS)
    mesh = _Topology(nodes, quads)
    rows: list[list] = []
    good = np.flatnonzero(qualities > cfg.threshold)
    if only is not None:
        good = np.intersect1d(good, np.asarray(only, dtype=np.int64))
    for e in good:
        rows.extend(_element_samples(mesh, int(e), float(qualities[e]), cfg, source, unit))
    frame = pd.DataFrame(rows, columns=COLUMNS)
    if cfg.deduplicate and len(frame):
        frame = frame.drop_duplicates(subset=[*STATE_COLUMNS, *TARGET_COLUMNS, "element"])
    frame["type"] = frame["type"].astype(np.int64)
    frame["element"] = frame["element"].astype(np.int64)
    return frame.reset_index(drop=True)


class _Topology:
    """Directed-edge ownership and vertex stars of a quad mesh."""

    def __init__(self, nodes: np.ndarray, quads: np.ndarray) -> None:
        self.nodes = nodes
        self.quads = quads
        self.owner: dict[tuple[int, int], int] = {}
        self.out_edges: dict[int, list[tuple[int, int]]] = defaultdict(list)  # v -> (w, elem)
        self.in_edges: dict[int, list[tuple[int, int]]] = defaultdict(list)  # v -> (u, elem)
        self.star: dict[int, list[int]] = defaultdict(list)
        for e, q in enumerate(quads.tolist()):
            for j in range(4):
                a, b = q[j], q[(j + 1) % 4]
                self.owner[(a, b)] = e
                self.out_edges[a].append((b, e))
                self.in_edges[b].append((a, e))
                self.star[a].append(e)
        # Vertices on the boundary of the whole mesh (an edge without a twin).
        self.boundary = {a for (a, b) in self.owner if (b, a) not in self.owner}

    def neighbours(self, e: int, limit: int) -> list[int]:
        near = {f for v in self.quads[e].tolist() for f in self.star[v]} - {e}
        if len(near) <= limit:
            return sorted(near)
        c = self.nodes[self.quads[e]].mean(axis=0)
        dist = {f: float(np.linalg.norm(self.nodes[self.quads[f]].mean(axis=0) - c)) for f in near}
        return sorted(sorted(near, key=lambda f: (dist[f], f))[:limit])


def _element_samples(mesh: _Topology, e: int, quality: float, cfg, source, unit) -> list[list]:
    q = mesh.quads[e].tolist()
    around = mesh.neighbours(e, cfg.max_neighbours)
    ring2 = sorted({g for f in around for g in mesh.neighbours(f, 64)} - set(around) - {e})
    rng = np.random.default_rng([cfg.seed, e, len(mesh.quads)])
    twins = [mesh.owner.get((q[(j + 1) % 4], q[j])) for j in range(4)]
    # Candidate fan vertices: anything within reach of this element.
    pts = mesh.nodes[q]
    reach = cfg.fan_radius * float(np.max(np.linalg.norm(np.roll(pts, -1, 0) - pts, axis=1)))
    centre = pts.mean(axis=0)
    d = np.linalg.norm(mesh.nodes - centre, axis=1)
    nearby = _Nearby(
        mesh, np.flatnonzero(d <= reach + float(np.max(np.linalg.norm(pts - centre, axis=1))))
    )
    out: list[list] = []
    for size in range(len(around) + 1):
        for removed in combinations(around, size):
            gone = set(removed)
            front = [t is None or t in gone for t in twins]
            chain = _chain(front)
            if chain is None:
                continue
            start, m = chain
            mask = sum(1 << around.index(f) for f in removed)
            draws = [set()] + [
                {g for g in ring2 if rng.random() < 0.5} for _ in range(cfg.second_ring_draws)
            ]
            for far in draws:
                ctx = _Config(mesh, gone | far, nearby)
                for rule, p0_at, target_at in _rules_for_chain(m):
                    if rule not in cfg.rules:
                        continue
                    sample = _sample(ctx, q, start, m, p0_at, rule, target_at, nearby, cfg, unit)
                    if sample is not None:
                        out.append([*sample, source, e, quality, mask])
    return out


def _chain(front: list[bool]) -> tuple[int, int] | None:
    """(first edge, number of edges) of the one run of front edges, or None."""
    m = sum(front)
    if m == 0 or m == 4:
        return None
    for s in range(4):
        if front[s] and not front[s - 1]:
            if all(front[(s + j) % 4] for j in range(m)):
                return s, m
            return None
    return None


def _rules_for_chain(m: int) -> list[tuple[Rule, int, int]]:
    """(rule, position of P_0 in the chain, position of the output corner) for a chain."""
    if m == 2:
        return [(Rule.ADD_VERTEX, 1, 3)]
    if m == 3:
        return [(Rule.CLOSE_RIGHT, 1, 3), (Rule.CLOSE_LEFT, 2, 0)]
    return [(Rule.ADD_TWO, 0, 2)]


class _Nearby:
    """The vertices within fan reach of one element, with their element incidence, so that
    which of them lie on a configuration's boundary is two vectorised operations."""

    def __init__(self, mesh: _Topology, ids: np.ndarray) -> None:
        self.ids = ids
        self.xy = mesh.nodes[ids]
        elems = sorted({f for v in ids.tolist() for f in mesh.star[v]})
        self.column = {f: c for c, f in enumerate(elems)}
        self.incidence = np.zeros((len(ids), len(elems)), dtype=np.int64)
        for r, v in enumerate(ids.tolist()):
            for f in mesh.star[v]:
                self.incidence[r, self.column[f]] = 1
        self.degree = self.incidence.sum(axis=1)
        self.on_mesh_boundary = np.array([v in mesh.boundary for v in ids.tolist()], dtype=bool)
        self.row = {v: r for r, v in enumerate(ids.tolist())}
        self._sectors: dict = {}

    def sectors(self, l1: int, p0_id: int, r1: int, five: np.ndarray, radius: float):
        """Distances, sector indices, geometric eligibility and empty-sector points at P_0.

        They depend only on ``P_l1, P_0, P_r1``, which many configurations share: cached.
        """
        key = (l1, p0_id, r1)
        hit = self._sectors.get(key)
        if hit is not None:
            return hit
        p0 = five[2]
        a = five[3] - p0
        b = five[1] - p0
        width = math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b))
        if width <= 0.0:
            width += TWO_PI
        r = radius * math.hypot(a[0], a[1])
        dist, sector, ok, fallback = fan_sectors(p0, a, width, self.xy, r)
        for v in key:
            row = self.row.get(v)
            if row is not None:
                ok[row] = False
        hit = (dist, sector, ok, fallback)
        self._sectors[key] = hit
        return hit

    def boundary_mask(self, gone: set[int]) -> np.ndarray:
        removed = np.zeros(self.incidence.shape[1], dtype=np.int64)
        cols = [self.column[f] for f in gone if f in self.column]
        removed[cols] = 1
        count = self.incidence @ removed
        return (self.degree > count) & (self.on_mesh_boundary | (count > 0))


class _Config:
    """The region of one configuration: every element but the removed ones."""

    def __init__(self, mesh: _Topology, gone: set[int], nearby: _Nearby) -> None:
        self.mesh = mesh
        self.gone = gone
        self.nearby = nearby
        self._mask: np.ndarray | None = None

    def nearby_boundary(self) -> np.ndarray:
        if self._mask is None:
            self._mask = self.nearby.boundary_mask(self.gone)
        return self._mask

    def on_boundary(self, a: int, b: int) -> bool:
        owner = self.mesh.owner.get((a, b))
        if owner is None or owner in self.gone:
            return False
        twin = self.mesh.owner.get((b, a))
        return twin is None or twin in self.gone

    def step(self, prev: int, v: int, forward: bool) -> int | None:
        """The next boundary vertex after ``v`` (forward) or before it (backward)."""
        mesh = self.mesh
        if forward:
            options = [w for w, _ in mesh.out_edges[v] if self.on_boundary(v, w)]
        else:
            options = [u for u, _ in mesh.in_edges[v] if self.on_boundary(u, v)]
        if not options:
            return None
        if len(options) == 1:
            return options[0]
        # A pinch: continue with the edge that keeps the region on the left (the first one
        # clockwise from the edge we came along, seen from v).
        p = mesh.nodes[v]
        back = mesh.nodes[prev] - p
        base = math.atan2(back[1], back[0])

        def turn(w: int) -> float:
            d = mesh.nodes[w] - p
            a = (base - math.atan2(d[1], d[0])) % (2 * math.pi)
            return a if forward else (2 * math.pi - a) % (2 * math.pi)

        return min(options, key=turn)


def _sample(ctx: _Config, q, start, m, p0_at, rule, target_at, nearby, cfg, unit=None):
    nodes = ctx.mesh.nodes
    chain = [q[(start + j) % 4] for j in range(m + 1)]
    p0 = chain[p0_at]
    # Walk two vertices each way along the boundary from P_0.
    right = [chain[j] for j in range(p0_at + 1, len(chain))]
    left = [chain[j] for j in range(p0_at - 1, -1, -1)]
    while len(right) < 2:
        prev = right[-2] if len(right) >= 2 else p0
        last = right[-1] if right else p0
        nxt = ctx.step(prev, last, forward=True)
        if nxt is None:
            return None
        right.append(nxt)
    while len(left) < 2:
        # Walking backwards we arrive at each vertex from the one after it.
        prev = left[-2] if len(left) >= 2 else (p0 if left else right[0])
        last = left[-1] if left else p0
        nxt = ctx.step(prev, last, forward=False)
        if nxt is None:
            return None
        left.append(nxt)
    ids = [left[1], left[0], p0, right[0], right[1]]
    if len(set(ids)) < 5:
        return None  # a loop of four or fewer around here: closure, not a rule
    five = nodes[ids]
    frame = LocalFrame.from_points(five[2], five[3])
    fan = _fan(ctx, ids, five, nearby, cfg.fan_radius)
    local = frame.to_local(np.vstack([five, fan, nodes[q[(start + target_at) % 4]]])).ravel()
    if unit is not None:
        local[16:18] *= frame.scale / unit(five[2], frame.scale)
    return [*local[:16].tolist(), int(rule), float(local[16]), float(local[17])]


def _fan(ctx: _Config, ids, five: np.ndarray, nearby: _Nearby, radius: float) -> np.ndarray:
    """Nearest boundary vertices in the three sectors at ``P_0`` (as Front.fan_points)."""
    geo = nearby.sectors(ids[1], ids[2], ids[3], five, radius)
    dist, sector, ok_geo, fallback = geo
    ok = ctx.nearby_boundary() & ok_geo
    for v in (ids[0], ids[4]):
        row = nearby.row.get(v)
        if row is not None:
            ok[row] = False
    return nearest_in_sectors(nearby.xy, dist, sector, ok, fallback)


def samples_from_episodes(
    episodes: list[dict], cfg: ExtractionConfig | None = None
) -> tuple[pd.DataFrame, list[dict]]:
    """Samples from the qualifying episodes of A2C sampling (Table 5).

    ``episodes`` are :func:`freemesh.learn.a2c.train` records with their meshes. With
    ``cfg.max_episodes`` only that many qualifying episodes are used — those with the most good
    elements, ties to the earlier. Returns the samples and one row per episode used:
    total elements (#TE), valid elements (#vE), samples (#eS), samples per valid element (#S2E).
    """
    cfg = cfg or ExtractionConfig()
    ok = [r for r in episodes if "qualities" in r and qualifies(r["qualities"], cfg)]
    ok.sort(key=lambda r: (-int(np.count_nonzero(r["qualities"] > cfg.threshold)), r["episode"]))
    if cfg.max_episodes is not None:
        ok = ok[: cfg.max_episodes]
    frames, table = [], []
    for r in sorted(ok, key=lambda r: r["episode"]):
        q = np.asarray(r["qualities"])
        df = extract_samples(r["nodes"], r["quads"], cfg, f"a2c:{r['episode']}", q)
        valid = int(np.count_nonzero(q > cfg.threshold))
        frames.append(df)
        table.append(
            {
                "episode": r["episode"],
                "total_elements": len(q),
                "valid_elements": valid,
                "samples": len(df),
                "samples_per_valid_element": len(df) / max(valid, 1),
            }
        )
    samples = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=COLUMNS)
    return samples, table
