"""The primitive element extraction rules (Fig. 2, Fig. 18) and element validity (Fig. 13).

Every rule builds one quad at a reference vertex ``P_0`` of the front. The corners are listed
counter-clockwise, which — because the front is walked counter-clockwise with the region on its
left — is the front order followed by the new corners:

=====================  ============================  =======================================
rule                   quad (CCW)                    new vertices
=====================  ============================  =======================================
``ADD_VERTEX`` (0)     ``P_l1, P_0, P_r1, P``        one (Fig. 2b)
``CLOSE_RIGHT`` (1)    ``P_l1, P_0, P_r1, P_r2``     none: the edge ``P_r2 P_l1`` (Fig. 2c)
``CLOSE_LEFT`` (2)     ``P_l2, P_l1, P_0, P_r1``     none: the edge ``P_r1 P_l2`` (Fig. 2c)
``ADD_TWO`` (3)        ``P_0, P_r1, P, P + P_0-P_r1``two, a parallelogram on ``P_0 P_r1``
=====================  ============================  =======================================

``ADD_TWO`` is the rule of Fig. 2a that the paper left out ("will be implemented in the next
version"); its one predicted point ``P`` is the corner next to ``P_r1``. A new point that lands
close to an existing front vertex snaps to it; the element then touches the front away from its
chain and the region splits into two loops (see :meth:`freemesh.extraction.front.Front.cut`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from freemesh.extraction import kernels, validity_kernels
from freemesh.extraction.front import Front, Vertex
from freemesh.geom.quality import boundary_quality, quad_quality


class Rule(IntEnum):
    ADD_VERTEX = 0
    CLOSE_RIGHT = 1
    CLOSE_LEFT = 2
    ADD_TWO = 3


#: (vertices of the chain before P_0, after P_0) for each rule.
CHAIN = {
    Rule.ADD_VERTEX: (1, 1),
    Rule.CLOSE_RIGHT: (1, 2),
    Rule.CLOSE_LEFT: (2, 1),
    Rule.ADD_TWO: (0, 1),
}


@dataclass(frozen=True)
class Tolerances:
    """Validity thresholds, lengths relative to the local size ``L`` (mean chain edge length).

    ``min_corner_deg``: every corner of the quad strictly between this and ``180 - this``.
    ``min_gap``: new points keep this distance (times ``L``) from the front beyond the quad's
    own junctions, and new edges keep it from front vertices — closer leaves a sliver that no
    quad fills (Fig. 13, "too close").
    ``snap``: a new point this close (times ``L``) to a front vertex uses that vertex instead;
    at least ``min_gap``, so that a point near a vertex connects to it rather than failing.
    ``min_junction_deg``: the remaining region's angle at each junction (Fig. 15) at least this;
    a smaller one is a wedge that later quads only subdivide.
    """

    min_corner_deg: float = 2.0
    min_gap: float = 0.3
    snap: float = 0.4
    min_junction_deg: float = 20.0
    #: Quad area at least this times ``L**2`` ...
    min_area_ratio: float = 0.05
    #: ... and at least this (absolute, squared length units): no endless refinement of a wedge.
    min_area: float = 0.0

    @property
    def min_corner_sine(self) -> float:
        return math.sin(math.radians(self.min_corner_deg))


DEFAULT_TOLERANCES = Tolerances()


@dataclass(frozen=True)
class Candidate:
    """A proposed quad: where it attaches to the front and its corner coordinates (CCW)."""

    rule: Rule
    vertex: Vertex
    chain_before: int
    chain_after: int
    #: The corners after the chain, in CCW order: a node id (existing vertex) or None (new).
    other_ids: tuple[int | None, ...]
    quad: np.ndarray  # (4, 2), CCW
    local_size: float

    @property
    def chain_length(self) -> int:
        return self.chain_before + self.chain_after + 1


@dataclass(frozen=True)
class Validity:
    ok: bool
    reason: str = ""


VALID = Validity(True)


def propose(
    front: Front,
    vertex: Vertex,
    rule: Rule,
    point: np.ndarray | None = None,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    second: np.ndarray | None = None,
) -> Candidate:
    """Build the quad of ``rule`` at ``vertex``; ``point`` (global coordinates) for rules 0 and 3.

    For rule 3 ``second`` gives the fourth corner explicitly (default: the parallelogram's).
    New points within ``tolerances.snap * L`` of a front vertex of the same loop (not on the
    chain, visited once) snap to that vertex.
    """
    rule = Rule(rule)
    before, after = CHAIN[rule]
    k, i = vertex
    lp = front.loops[k]
    n = len(lp)
    length = before + after + 1
    start = (i - before) % n
    quad = np.empty((4, 2))
    for j in range(length):
        quad[j] = lp.pts[(start + j) % n]
    size = 0.0
    for j in range(length - 1):
        size += math.hypot(quad[j + 1, 0] - quad[j, 0], quad[j + 1, 1] - quad[j, 1])
    size /= length - 1
    if rule in (Rule.CLOSE_RIGHT, Rule.CLOSE_LEFT):
        return Candidate(rule, vertex, before, after, (), quad, size)
    if point is None:
        raise ValueError(f"rule {rule.name} needs a point")
    news = [np.asarray(point, dtype=np.float64).reshape(2)]
    if rule is Rule.ADD_TWO:
        news.append(news[0] + (quad[0] - quad[1]) if second is None else np.asarray(second, float))
    tol = tolerances.snap * size
    ids: list[int | None] = []
    for j, q in enumerate(news):
        at = kernels.snap_position(lp.pts, lp.ids, start, length, q[0], q[1], tol, kernels.ALL)
        ids.append(int(lp.ids[at]) if at >= 0 else None)
        quad[length + j] = lp.pts[at] if at >= 0 else q
    return Candidate(rule, vertex, before, after, tuple(ids), quad, size)


def _corner_ids(cand: Candidate, lp) -> np.ndarray:
    """The quad's corners as node ids, new points as distinct negatives (-1 - j)."""
    n = len(lp)
    start = (cand.vertex[1] - cand.chain_before) % n
    out = np.empty(4, dtype=np.int64)
    for j in range(cand.chain_length):
        out[j] = lp.ids[(start + j) % n]
    for j, o in enumerate(cand.other_ids):
        out[cand.chain_length + j] = o if o is not None else -1 - j
    return out


def _run_checks(
    front: Front, cand: Candidate, tolerances: Tolerances
) -> tuple[int, np.ndarray]:
    """Tests 1-4 of :func:`check` compiled
    (:func:`freemesh.extraction.validity_kernels.check_quad`): the reason code and the junction
    angles (their count in entry 7, -1: the loop is the quad)."""
    lp = front.loops[cand.vertex[0]]
    n = len(lp)
    out = np.empty(8)
    if cand.chain_length > n:
        out[7] = 0.0
        return -1, out
    min_area = max(tolerances.min_area_ratio * cand.local_size**2, tolerances.min_area)
    code = validity_kernels.check_quad(
        lp.pts,
        lp.ids,
        lp.angles,
        (cand.vertex[1] - cand.chain_before) % n,
        cand.chain_length,
        cand.quad,
        _corner_ids(cand, lp),
        tolerances.min_corner_sine,
        min_area,
        math.radians(tolerances.min_junction_deg),
        tolerances.min_gap * cand.local_size,
        out,
        validity_kernels.ALL,
    )
    return code, out


def check(front: Front, cand: Candidate, tolerances: Tolerances = DEFAULT_TOLERANCES) -> Validity:
    """Whether the candidate quad can be cut off (Fig. 13): the reasons, cheapest test first.

    1. the quad is strictly convex and counter-clockwise (every corner within
       ``(min_corner, 180 - min_corner)``), and not smaller than the area floor;
    2. at every existing corner where new edges meet the front, the quad fits inside the front's
       corner there, i.e. leaves into the region (a point *outside the remaining region*), and
       leaves at least ``min_junction_deg`` of it (no sliver);
    3. no new edge crosses the front;
    4. new points keep ``min_gap * L`` from the rest of the front and front vertices keep it from
       new edges (so nothing touches, and no sliver is left);
    5. every loop that would remain has an even number of edges (else it has no quad mesh), and
       one left with four vertices is a strictly convex quad.

    Together 2-4 imply the quad lies inside the region, hence overlaps no earlier element: a front
    vertex inside the quad would need a front edge entering it, which must cross or touch a new
    edge (the front is simple and leaves shared corners outside the quad, tests 2 and the
    snapped-corner test). Tests 1-4 are compiled (:mod:`freemesh.extraction.validity_kernels`).
    """
    code, _ = _run_checks(front, cand, tolerances)
    return _validity(front, cand, tolerances, code)


def check_reward(
    front: Front, cand: Candidate, tolerances: Tolerances = DEFAULT_TOLERANCES
) -> tuple[Validity, float]:
    """:func:`check` and, for a valid quad, its eq. 18 reward (:func:`reward_of`) in one pass."""
    code, out = _run_checks(front, cand, tolerances)
    validity = _validity(front, cand, tolerances, code)
    if not validity.ok:
        return validity, 0.0
    eta_e, eta_b = _qualities(cand, out)
    return validity, math.sqrt(eta_e * eta_b)


def _validity(front: Front, cand: Candidate, tolerances: Tolerances, code: int) -> Validity:
    if code < 0:
        return Validity(False, "front too short for the rule")
    if code > 0:
        return Validity(False, validity_kernels.REASONS[code])
    lp = front.loops[cand.vertex[0]]
    if len(lp) == cand.chain_length:
        return VALID  # the loop itself is the quad
    return _remainder(front, cand, tolerances)


def _remainder(front: Front, cand: Candidate, tolerances: Tolerances) -> Validity:
    """What the cut leaves must still be meshable (test 5, compiled:
    :func:`freemesh.extraction.validity_kernels.remainder_ok`).

    Every remaining loop needs an even edge count (``4Q = 2I + E``), and a loop left with four
    vertices is one quad, so it must be strictly convex.
    """
    lp = front.loops[cand.vertex[0]]
    code = validity_kernels.remainder_ok(
        front.nodes,
        lp.ids,
        (cand.vertex[1] - cand.chain_before) % len(lp),
        cand.chain_length,
        cand.quad,
        _corner_ids(cand, lp),
        tolerances.min_corner_sine,
    )
    return Validity(False, validity_kernels.REASONS[code]) if code else VALID


def apply(front: Front, cand: Candidate) -> int:
    """Cut the candidate off the front; returns the element index."""
    others: list[int | np.ndarray] = []
    for j, o in enumerate(cand.other_ids):
        others.append(o if o is not None else cand.quad[cand.chain_length + j])
    return front.cut(cand.vertex, cand.chain_before, cand.chain_after, others)


def junction_angles(front: Front, cand: Candidate) -> list[float]:
    """The new boundary angles of Fig. 15, in degrees, for eq. 17.

    The remaining region's angles where the quad's new edges meet the old front (see
    :func:`freemesh.extraction.validity_kernels.corner_remainders`): two for an ordinary cut; a
    quad that closes its loop leaves none. Raises ValueError for a quad that leaves the region.
    """
    lp = front.loops[cand.vertex[0]]
    n = len(lp)
    out = np.empty(8)
    count = validity_kernels.corner_remainders(
        lp.pts,
        lp.ids,
        lp.angles,
        (cand.vertex[1] - cand.chain_before) % n,
        cand.chain_length,
        cand.quad,
        _corner_ids(cand, lp),
        out,
    )
    if count < 0:
        raise ValueError("the quad leaves the region: no boundary angles")
    return [math.degrees(r) for r in out[:count]]


def evaluate(front: Front, cand: Candidate) -> tuple[float, float]:
    """``(eta_e, eta_b)`` of a valid candidate (eq. 14 and eq. 17).

    With the usual two junction angles eta_b is eq. 17 exactly; with more (a quad that splits
    the region) it is the geometric mean of ``min(theta, 60) / 60`` over all of them, and 1
    when the quad closes its loop.
    """
    angles = junction_angles(front, cand)
    out = np.empty(8)
    out[: len(angles)] = np.radians(angles)
    out[7] = len(angles)
    return _qualities(cand, out)


def _qualities(cand: Candidate, remainders: np.ndarray) -> tuple[float, float]:
    eta_e = quad_quality(cand.quad)
    count = int(remainders[7])
    if count <= 0:
        return eta_e, 1.0
    angles = [math.degrees(r) for r in remainders[:count]]
    if count == 2:
        return eta_e, float(boundary_quality(angles[0], angles[1]))
    prod = math.prod(min(max(a, 0.0), 60.0) / 60.0 for a in angles)
    return eta_e, prod ** (1.0 / count)


def reward_of(front: Front, cand: Candidate) -> float:
    """Eq. 18 for a valid candidate: the element's quality and the boundary it leaves."""
    eta_e, eta_b = evaluate(front, cand)
    return math.sqrt(eta_e * eta_b)


def choice_key(front: Front, cand: Candidate) -> tuple:
    """What identifies a choice at a given front: its rule and corners (new ones by position)."""
    chain = front.chain_ids(cand.vertex, cand.chain_before, cand.chain_after)
    others = tuple(
        o if o is not None else tuple(np.round(cand.quad[cand.chain_length + j], 9))
        for j, o in enumerate(cand.other_ids)
    )
    return (int(cand.rule), tuple(chain), others)
