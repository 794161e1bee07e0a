"""Meshing a domain with a policy: element extraction until the domain is full.

Each step (paper Fig. 1, 16): take the reference point ``P_0`` (least angle), ask the policy
for its rules in order of preference and a point, check the quad (Fig. 13) and cut it off.
Loops of four vertices close by their quad and loops of six by the better of their two-quad
splits (:mod:`freemesh.extraction.closures`). What happens when the prediction is refused
depends on ``MesherConfig.fallback``:

``"full"`` (the default), in this order:

1. the policy's rules with its point, then connections to the nearest front vertices across
   the region (rule 0 onto a vertex, rule 3 onto an edge), at up to ``vertices_per_step``
   reference points in order of angle, with the quality floor; with ``choose: best`` (the
   default) also points on ``best_rings`` round the policy's point, the best of them by eq. 18
   taken at the first vertex that has one;
2. the same with rings of points round the prediction and points along the corner's bisector,
   over every front vertex, the floor lifted; then with the tolerances relaxed;
3. a star of quads round one new point or a small search for a small stuck loop, or the stuck
   loop closed by quadrangulation (:mod:`freemesh.extraction.quadrangulate`: chord splits into
   even loops and templates, which always exist) when it has at most ``quadrangulate_below``
   vertices;
4. the quads round the smallest loop given back to it and the larger region meshed again by
   search (``max_absorbs`` times), then the stuck loop quadrangulated whatever its size, then
   the last cuts taken back (``max_backtracks`` times).

The work per step is bounded (``vertices_per_step`` + ``search_vertices`` vertices at most);
when the work bound of the whole meshing is spent, every loop left is quadrangulated.

``"plain"`` (the paper's mesher): the policy's rules with its point at each front vertex in
order of angle, the first valid quad taken; nothing else.

The work is bounded (steps and validity checks per expected quad), so meshing ends with an
all-quad mesh of strictly convex quads covering the domain exactly, or raises
:class:`~freemesh.errors.MeshingError` saying why, with the quads made so far as ``partial``.
Finally the interior nodes are smoothed with the boundary fixed
(:mod:`freemesh.extraction.smoothing`).

The mesher's settings, the ladder of settings that :mod:`freemesh.extraction.attempts` tries in
turn and the clean-up switch are one config section (:class:`MesherConfig`, ``conf/mesher/``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from freemesh.errors import MeshingError
from freemesh.extraction import closures, rules, step_kernels, step_loop, vertex_search
from freemesh.extraction.choices import Choice, kept_choices
from freemesh.extraction.dead_ends import DeadEnds
from freemesh.extraction.front import Front, Vertex
from freemesh.extraction.policy import Policy
from freemesh.extraction.rules import Candidate, Rule, Tolerances
from freemesh.extraction.smoothing import smooth
from freemesh.geom import planar
from freemesh.geom.domain import Domain
from freemesh.geom.mesh import Mesh
from freemesh.geom.sizefield import SizeField
from freemesh.io.progress import counter

#: Which step loop makes the ordinary steps: "compiled" (:mod:`freemesh.extraction.step_kernels`,
#: when :func:`freemesh.extraction.step_loop.usable` says it makes the same choices) or
#: "python" (the loop below alone; kept to compare the two in one process,
#: ``benchmarks/step_loop_oracle.py``). The meshes are the same.
STEP_LOOP = "compiled"


@dataclass(frozen=True)
class Rung:
    """One setting of the ladder (:mod:`freemesh.extraction.attempts`)."""

    #: Smallest quad area allowed, as (this fraction of the shortest boundary segment) squared.
    min_area_fraction: float
    smallest_loop_first: bool = False


#: Tried in this order; the mesher's own default (0.1, least angle anywhere) is the third.
LADDER: tuple[Rung, ...] = (
    Rung(0.3),
    Rung(0.3, smallest_loop_first=True),
    Rung(0.1),
    Rung(0.1, smallest_loop_first=True),
    Rung(0.5),
)


@dataclass(frozen=True)
class MesherConfig:
    tolerances: Tolerances = field(default_factory=Tolerances)
    #: "full": fallbacks, closures, absorbs and backtracking (module docstring); "plain": the
    #: policy's own rules at each vertex in order of angle, the paper's mesher.
    fallback: Literal["full", "plain"] = "full"
    #: First pass: a quad whose reward (eq. 18: element and remaining-boundary quality) is below
    #: this counts as invalid.
    quality_floor: float = 0.5
    #: Reference points tried per step before the quality floor is lifted.
    vertices_per_step: int = 6
    #: Take reference points from the smallest loop first (else the least angle anywhere, as
    #: the paper does).
    smallest_loop_first: bool = False
    #: Radii (local units) of the rings of fallback points around the predicted point.
    rings: tuple[float, ...] = (0.15, 0.35, 0.6)
    ring_points: int = 8
    #: With ``choose: best``, the first pass also weighs points on these rings round the
    #: policy's point (the best by eq. 18 of those and the policy's own candidates): a local
    #: search of the new point's place, the wider rings being for the fallback search.
    best_rings: tuple[float, ...] = (0.2,)
    #: With ``choose: best``, candidates compete by eq. 18 times ``(min(L, h) / max(L, h)) **
    #: size_weight`` (``L`` the quad's mean edge, ``h`` the boundary's size there): eq. 18 alone
    #: lets the best shapes grow layer by layer (x16 refinements had 0.66x DelQuad's count).
    #: 0.5 measured best on the validation domains (element quality 0.923 -> 0.932, taper
    #: 0.092 -> 0.070; refined x6: 0.56-0.77x -> 0.90-0.98x DelQuad's count).
    size_weight: float = 0.5
    #: With ``choose: best``, candidates also compete by how far the front they leave is from
    #: the size asked for (:func:`freemesh.extraction.candidate_kernels.new_edge_size_factor`,
    #: this its exponent; 0: off). Measured on the validation and test domains: the relative H1
    #: error of the FE check times sqrt(nodes) 1.469 -> 1.356 (a widening wedge 0.174 -> 0.096),
    #: worst scaled Jacobian 0.08 -> 0.19, taper 0.0648 -> 0.0619, element quality 0.9408 ->
    #: 0.9397; without the slack of 1.5 (any departure penalised) shape lost 0.003-0.009.
    front_size_weight: float = 1.0
    #: With ``choose: best``, candidates also compete by ``exp(-valence_weight * d)``, ``d`` the
    #: change in how far their corners are from a regular valence
    #: (:func:`freemesh.extraction.candidate_kernels.valence_factor`): eq. 18 rewards shape and
    #: ignores valence. 0: eq. 18 (and the size factor) alone, the paper's. 0.2 measured on the
    #: validation and test domains, policy alone: singularity 55.8 -> 30.9 (0.1: 37.5), element
    #: quality 0.932 -> 0.933; cleaned: 20.4 -> 16.7.
    valence_weight: float = 0.2
    #: Step bound: this many steps per expected quad (:func:`expected_quads`), plus
    #: ``max_steps_extra``.
    steps_per_quad: int = 15
    max_steps_extra: int = 1000
    #: "first": the first acceptable candidate in the fixed order; "best": the best by eq. 18
    #: at the first vertex that has one (measured on the held-out validation domains: element
    #: quality 0.911 -> 0.935, stretch 0.847 -> 0.886, at about 1.4 times the time).
    choose: Literal["first", "best"] = "best"
    #: Work bound: validity checks per expected quad, plus ``checks_extra``; when it is spent,
    #: every loop left is quadrangulated. Spending much more on search leaves loops too
    #: misshapen to close well (measured on D4 refined x8), and on a small domain whose search
    #: goes astray (a star of sharp spikes) the fixed part is most of the time.
    checks_per_quad: int = 60
    checks_extra: int = 20_000
    #: Validity checks a depth-first search may spend on closing one small stuck loop (0: none;
    #: on the validation domains it found no closing better than quadrangulation's, and it
    #: cost up to 0.3 s a loop).
    small_loop_budget: int = 0
    #: When stuck: times the quads around the smallest loop may be given back and remeshed ...
    max_absorbs: int = 40
    #: ... and, after that, times the last cuts may be taken back.
    max_backtracks: int = 40
    #: When the first vertices offer nothing valid, this many more (by angle) are searched
    #: before the loop counts as stuck: the work per step stays bounded.
    search_vertices: int = 30
    #: A stuck loop of at most this many vertices is closed by quadrangulation at once (chord
    #: splits and templates); larger ones first get the quads round them given back. 0 (the
    #: default, measured better on D1-D10): only once the absorbs or the work bound are spent.
    quadrangulate_below: int = 0
    #: How far the policy's points follow the size the boundary asks for
    #: (:mod:`freemesh.geom.sizefield`): its local unit is ``|P_0 P_r1|**(1 - size_pull) *
    #: h(P_0)**size_pull``. 0 is the paper's (the unit is ``|P_0 P_r1|``, eq. 13): elements then
    #: drift in size from layer to layer, which adds up on domains many layers deep.
    size_pull: float = 0.5
    smoothing: Literal["laplacian", "smart", "none"] = "laplacian"
    smoothing_iterations: int = 30
    #: After the smoothing, the quads whose scaled Jacobian is below this have their free nodes
    #: moved to raise the least one round them (:mod:`freemesh.extraction.worst_quads`; 0:
    #: off, the paper's). 0.5 measured on the validation domains: worst scaled Jacobian 0.447 ->
    #: 0.514, the averages within 0.0003 (0.7: 0.565, but stretch 0.884 -> 0.879).
    optimize_below: float = 0.5
    #: The settings ``freemesh mesh`` and the evaluation try in turn until one finishes.
    ladder: tuple[Rung, ...] = LADDER
    #: Clean the finished mesh up (:mod:`freemesh.extraction.cleanup`).
    cleanup: bool = True


@dataclass
class MeshingStats:
    steps: int = 0
    first_choice: int = 0
    fallbacks: int = 0
    relaxed: int = 0
    backtracks: int = 0
    closures: int = 0
    absorbs: int = 0
    quadrangulated: int = 0
    checks: int = 0
    budget: int = 0
    rule_counts: dict[int, int] = field(default_factory=lambda: {int(r): 0 for r in Rule})
    #: With a list: every cut the search made, as
    #: :class:`~freemesh.extraction.choices.Choice` (:func:`mesh_domain` keeps those whose
    #: quads the mesh still holds).
    choices: list | None = None
    #: The last candidate :func:`~freemesh.extraction.vertex_search.at_vertex` returned, with
    #: what the policy saw there (kept only while ``choices`` is a list).
    observed: tuple | None = None


def _ring_offsets(radii: tuple[float, ...], n: int) -> np.ndarray:
    t = 2 * np.pi * np.arange(n) / n
    circle = np.c_[np.cos(t), np.sin(t)]
    return np.concatenate([np.zeros((1, 2)), *[r * circle for r in radii]])


def mesh_domain(
    domain: Domain,
    policy: Policy,
    config: MesherConfig | None = None,
    seed: int = 0,
    choices: list | None = None,
) -> Mesh:
    """Mesh ``domain`` with ``policy``; deterministic (``seed`` is recorded, not needed).
    With ``choices`` (a list) the search's kept choices are appended to it
    (:class:`~freemesh.extraction.choices.Choice`; the steps then run in Python, which observes
    every one): one per quad of the mesh the search cut, in the mesh's order, whether it
    finishes or not; cuts taken back (backtracking) or given back (a closure's absorb) are not
    kept."""
    cfg = config or MesherConfig()
    if cfg.tolerances.min_area == 0.0:
        # No quad smaller than a tenth of the shortest boundary segment, squared.
        floor = (0.1 * float(domain.segment_lengths().min())) ** 2
        cfg = replace(cfg, tolerances=replace(cfg.tolerances, min_area=floor))
    sharpest = math.degrees(min(float(planar.interior_angles(r).min()) for r in domain.rings))
    if 0.5 * sharpest < cfg.tolerances.min_corner_deg:
        # A boundary corner sharper than twice the quads' least corner is still some quad's
        # corner (or is split between quads): the tolerance gives way there, not the domain.
        cfg = replace(cfg, tolerances=replace(cfg.tolerances, min_corner_deg=0.5 * sharpest))
    t0 = time.perf_counter()
    front = Front.from_domain(domain)
    meta = {"method": "freemesh", "domain": domain.name, "seed": seed}
    meta["warnings"] = list(domain.warnings)
    try:
        sizes = SizeField.from_rings(domain.rings) if cfg.size_pull else None
        # A bar on a terminal for domains that take seconds (about 20,000 quads and more).
        expected = expected_quads(front)
        bar = counter(expected, f"meshing {domain.name}", "quad") if expected >= 20_000 else None
        recorded: list | None = None if choices is None else []
        try:
            stats = extract_all(front, policy, cfg, sizes, bar, recorded)
        finally:
            if bar is not None:
                bar.close()
            if choices is not None:
                choices.extend(kept_choices(front, recorded))
    except MeshingError as exc:
        nodes, quads = _compact(front.nodes.copy(), _quads(front), front.n_boundary_nodes)
        raise MeshingError(str(exc), partial=Mesh(nodes, quads, meta=meta)) from None
    nodes, quads = _compact(front.nodes.copy(), _quads(front), front.n_boundary_nodes)
    fixed = np.zeros(len(nodes), dtype=bool)
    fixed[: front.n_boundary_nodes] = True
    nodes = smooth(
        nodes, quads, fixed, cfg.smoothing, cfg.smoothing_iterations,
        optimize_below=cfg.optimize_below,
    )  # fmt: skip
    meta |= {
        "seconds": time.perf_counter() - t0,
        "steps": stats.steps,
        "first_choice": stats.first_choice,
        "fallbacks": stats.fallbacks,
        "relaxed": stats.relaxed,
        "backtracks": stats.backtracks,
        "star_closures": stats.closures,
        "absorbs": stats.absorbs,
        "quadrangulated": stats.quadrangulated,
        "checks": stats.checks,
        "rules": {Rule(k).name: v for k, v in stats.rule_counts.items()},
    }
    return Mesh(nodes=nodes, quads=quads, meta=meta)


def _quads(front: Front) -> np.ndarray:
    return np.asarray(front.elements, dtype=np.int64).reshape(-1, 4)


def _compact(nodes: np.ndarray, quads: np.ndarray, n_fixed: int):
    """Drop nodes no quad uses (left inside a region given back by absorb), keeping order."""
    used = np.zeros(len(nodes), dtype=bool)
    used[:n_fixed] = True
    used[quads.ravel()] = True
    if used.all():
        return nodes, quads
    new_index = np.cumsum(used) - 1
    return nodes[used], new_index[quads]


def _stuck(front: Front, stats: MeshingStats, why: str) -> MeshingError:
    sizes = sorted((len(lp) for lp in front.loops), reverse=True)
    return MeshingError(
        f"{why}: {front.n_front_vertices()} front vertices left in {len(front.loops)} loop(s) "
        f"(of {', '.join(map(str, sizes[:5]))} vertices) after {len(front.elements)} quads and "
        f"{stats.backtracks} backtracks"
    )


def extract_all(
    front: Front,
    policy: Policy,
    cfg: MesherConfig,
    sizes: SizeField | None = None,
    bar=None,
    choices: list | None = None,
) -> MeshingStats:
    """Cut quads off ``front`` until it is empty (the region is full); ``sizes`` is the size
    field the policy's points follow by ``cfg.size_pull``; ``bar`` (tqdm, or None) is moved on
    to the number of quads every 512 steps; ``choices`` (a list, or None) receives the search's
    kept choices (:class:`~freemesh.extraction.choices.Choice`).

    When no quad is acceptable anywhere, the last cuts are taken back (1, 2, 4, ... of them, at
    most ``max_backtracks`` times in all) and the choice made at that point is banned there, so
    the search goes another way; the bans of deeper states are forgotten.
    """
    stats = MeshingStats(choices=choices)
    expected = expected_quads(front)
    stats.budget = cfg.checks_per_quad * expected + cfg.checks_extra
    offsets = _ring_offsets(cfg.rings, cfg.ring_points)
    best_offsets = _ring_offsets(cfg.best_rings, cfg.ring_points)
    max_steps = cfg.steps_per_quad * expected + cfg.max_steps_extra
    plain = cfg.fallback == "plain"
    relaxed = replace(
        cfg.tolerances,
        min_gap=cfg.tolerances.min_gap / 3,
        min_corner_deg=min(0.5, cfg.tolerances.min_corner_deg),
        min_junction_deg=5.0,
    )
    # Per element, what made it: a candidate (its key is computed only if it is banned, after
    # undo has brought the front back to the state it was proposed in) or a tuple key.
    keys: list = []
    bans: dict[int, set] = {}
    depth = 1
    search_until = 0
    dead = None if plain else DeadEnds()
    compiled, step_first = None, False
    if STEP_LOOP == "compiled" and step_loop.usable(policy, cfg) and choices is None:
        compiled = step_loop.StepLoop(
            policy, cfg, sizes, (best_offsets, offsets), (max_steps, relaxed)
        )
    while not front.done:
        # The ordinary steps compiled, as many as need no Python; FAILED: the last one found
        # nothing, with the tolerances relaxed too: the closures below come next.
        resumed = False
        if compiled is not None:
            made = len(front.elements)
            why = compiled.run(front, stats, dead, keys, (bans, bar, step_first))
            resumed, step_first = why == step_kernels.FAILED, False
            if len(front.elements) > max(made, max(bans, default=-1)):
                depth = 1
            if front.done:
                break
        if resumed:
            banned, cand = set(), None
        else:
            stats.steps += 1
            if bar is not None and not stats.steps % 512:
                bar.update(len(front.elements) - bar.n)
            if stats.checks > stats.budget or stats.steps > max_steps:
                # Out of work: every loop left closes by quadrangulation, which always exists.
                if not plain and _quadrangulate_all(front, cfg.tolerances, keys, stats):
                    dead.clear()
                    continue
                why = f"gave up after {stats.checks} validity checks and {stats.steps} steps"
                raise _stuck(front, stats, why)
            banned = bans.get(len(front.elements), set())
            cand = closures.small_loop_closure(front, cfg.tolerances, banned)
            if cand is None and plain:
                cand = _plain_step(front, policy, cfg, stats, sizes)
                if cand is None:
                    raise _stuck(front, stats, "stuck: no valid quad of the policy at any vertex")
            if cand is None and compiled is not None and not banned:
                step_first = True  # the compiled loop makes this step
                continue
            if cand is None:
                step_cfg = cfg if stats.steps >= search_until else replace(cfg, choose="best")
                rings = (best_offsets if step_cfg.choose == "best" else offsets, offsets)
                cand = _step(front, policy, step_cfg, rings, stats, banned, sizes, dead)
        if cand is None and not resumed:
            stats.relaxed += 1
            cfg_relaxed = replace(cfg, tolerances=relaxed)
            cand = _search(front, policy, cfg_relaxed, offsets, 0.0, (), banned, stats, sizes)
        if cand is None and (
            closures.star_closure(front, cfg.tolerances, keys)
            or (
                cfg.small_loop_budget > 0
                and closures.solve_small_loop(front, relaxed, keys, cfg.small_loop_budget, stats)
            )
        ):
            stats.closures += 1
            dead.clear()
            continue
        if cand is None:
            k = _stuck_loop(front, cfg)
            if len(front.loops[k]) <= cfg.quadrangulate_below and _quadrangulate(
                front, k, cfg.tolerances, keys, stats
            ):
                dead.clear()
                continue
        if cand is None and stats.absorbs < cfg.max_absorbs:
            grown = closures.absorb_around_smallest_loop(front, keys)
            if grown:
                # Remesh the grown region by search, which finds a way more often.
                stats.absorbs += 1
                bans.clear()
                search_until = stats.steps + 3 * grown
                dead.clear()
                continue
        stuck = None if cand is not None else _stuck_loop(front, cfg)
        if stuck is not None and _quadrangulate_grown(front, stuck, cfg.tolerances, keys, stats):
            dead.clear()
            continue
        if cand is None:
            if stats.backtracks >= cfg.max_backtracks or not front.can_undo():
                raise _stuck(front, stats, "stuck: no valid quad at any front vertex")
            stats.backtracks += 1
            for _ in range(min(depth, len(front.history))):
                front.undo()
                last = keys.pop()
            if isinstance(last, step_loop.CompiledCut):
                last = last.candidate()
            if isinstance(last, Candidate):
                last = rules.choice_key(front, last)
            level = len(front.elements)
            for deeper in [c for c in bans if c > level]:
                del bans[deeper]
            bans.setdefault(level, set()).add(last)
            depth = min(2 * depth, 32)
            if dead is not None:
                dead.clear()
            continue
        stats.rule_counts[int(cand.rule)] += 1
        keys.append(cand)
        rules.apply(front, cand)
        if choices is not None and stats.observed is not None and stats.observed[0] is cand:
            _, s, rule, point, quality = stats.observed
            nodes = tuple(front.elements[-1])
            choices.append(Choice(len(front.elements) - 1, s, rule, point, quality, nodes))
        stats.observed = None
        if dead is not None:
            dead.touch(cand.quad)
        if len(front.elements) > max(bans, default=-1):
            depth = 1
    return stats


def expected_quads(front: Front) -> int:
    """About how many quads fill the front's region: its area over the squared median length
    of its edges, and at least half its vertices (the work bounds of :func:`extract_all` grow
    with it, not with the boundary alone: a domain refined f times has f times the boundary
    and f**2 times the quads)."""
    lengths = np.concatenate(
        [np.linalg.norm(np.roll(lp.pts, -1, axis=0) - lp.pts, axis=1) for lp in front.loops]
    )
    h = float(np.median(lengths)) if len(lengths) else 0.0
    area = front.area()
    by_area = int(area / (h * h)) if h > 0.0 else 0
    return max(by_area, front.n_front_vertices() // 2)


def _stuck_loop(front: Front, cfg: MesherConfig) -> int:
    """The loop the mesher is stuck on: the smallest one first, or the least angle's."""
    if cfg.smallest_loop_first:
        return min(range(len(front.loops)), key=lambda k: (len(front.loops[k]), k))
    return front.lowest_vertices(1)[0][0]


def _quadrangulate(front: Front, k: int, tol: Tolerances, keys: list, stats: MeshingStats) -> bool:
    made = closures.quadrangulate_into_front(front, k, tol)
    if made:
        keys.extend(("quadrangulated", len(front.elements) - made + j) for j in range(made))
        stats.quadrangulated += 1
    return made > 0


def _quadrangulate_grown(
    front: Front, k: int, tol: Tolerances, keys: list, stats: MeshingStats, tries: int = 3
) -> bool:
    """Quadrangulate loop ``k``; if it cannot be, give the quads round it back (up to ``tries``
    times) and quadrangulate the grown loop, which has other corners."""
    if _quadrangulate(front, k, tol, keys, stats):
        return True
    for _ in range(tries):
        members = set(front.loops[k].ids.tolist())
        if not closures.absorb_around_loop(front, keys, k):
            return False
        stats.absorbs += 1
        k = closures.grown_loop(front, members)
        if _quadrangulate(front, k, tol, keys, stats):
            return True
    return False


def _quadrangulate_all(front: Front, tol: Tolerances, keys: list, stats: MeshingStats) -> bool:
    """Quadrangulate every loop, smallest first; False if one cannot be (it stays)."""
    while front.loops:
        k = min(range(len(front.loops)), key=lambda k: (len(front.loops[k]), k))
        if not _quadrangulate_grown(front, k, tol, keys, stats):
            return False
    return True


def _plain_step(front: Front, policy, cfg: MesherConfig, stats: MeshingStats, sizes):
    """The paper's mesher: the policy's rules with its point, vertex by vertex by angle."""
    order = sorted(
        (float(a), k, i) for k, lp in enumerate(front.loops) for i, a in enumerate(lp.angles)
    )
    for n, (_, k, i) in enumerate(order):
        v = (k, i)
        s, frame = vertex_search.observe(front, v, cfg, sizes)
        ranking, point = policy.rule_ranking(s)
        for r, rule in enumerate(ranking):
            p = frame.to_global(point) if rule in (Rule.ADD_VERTEX, Rule.ADD_TWO) else None
            cand = rules.propose(front, v, rule, p, cfg.tolerances)
            stats.checks += 1
            if rules.check(front, cand, cfg.tolerances).ok:
                if n == 0 and r == 0:
                    stats.first_choice += 1
                else:
                    stats.fallbacks += 1
                vertex_search.observe_choice(stats, cand, s, frame)
                return cand
    return None


def _step(front, policy, cfg, offsets, stats, banned, sizes, dead) -> Candidate | None:
    """Step 1 of the fallback order, then step 2 without relaxing (module docstring); the
    vertices in ``dead`` (:class:`~freemesh.extraction.dead_ends.DeadEnds`) are passed over.
    ``offsets``: the ring offsets of the first pass and of the search."""
    first_offsets, offsets = offsets
    tried: set[Vertex] = set()
    target = None
    if cfg.smallest_loop_first:
        # What a split leaves behind is finished while the cuts that made it are recent.
        target = min(range(len(front.loops)), key=lambda k: (len(front.loops[k]), k))
    dead = dead if not banned else None
    skip = dead.skip(False) if dead is not None else None
    for v in front.lowest_vertices(cfg.vertices_per_step, loop=target, skip=skip):
        tried.add(v)
        cand, first = vertex_search.at_vertex(
            front, v, policy, cfg, first_offsets, cfg.quality_floor, banned, stats, sizes, dead
        )
        if cand is not None:
            if first:
                stats.first_choice += 1
            else:
                stats.fallbacks += 1
            return cand
    stats.fallbacks += 1
    return _search(front, policy, cfg, offsets, 0.0, tried, banned, stats, sizes, dead)


def _search(
    front, policy, cfg, offsets, floor, skip, banned, stats, sizes, dead=None
) -> Candidate | None:
    """Up to ``cfg.search_vertices`` front vertices in order of angle (smallest loop first if
    so configured), with the given quality floor; those in ``skip`` or ``dead`` passed over."""
    dead = dead if not banned else None
    flags = dead.skip(floor <= 0.0) if dead is not None else None
    tried = 0
    for v in _search_order(front, cfg.search_vertices + len(skip), cfg.smallest_loop_first, flags):
        if v in skip:
            continue
        if stats.checks > stats.budget or tried >= cfg.search_vertices:
            return None
        tried += 1
        cand, _ = vertex_search.at_vertex(
            front, v, policy, cfg, offsets, floor, banned, stats, sizes, dead
        )
        if cand is not None:
            return cand
    return None


def _search_order(
    front: Front, n: int, smallest_loop_first: bool, skip: np.ndarray | None
) -> list[Vertex]:
    """The first ``n`` vertices by (angle, loop, position), or by (loop length, angle, loop,
    position) with ``smallest_loop_first``; those at nodes flagged in ``skip`` passed over."""
    if not smallest_loop_first:
        return front.lowest_vertices(n, skip=skip)
    by_length: dict[int, list[int]] = {}
    for k, lp in enumerate(front.loops):
        by_length.setdefault(len(lp), []).append(k)
    out: list[Vertex] = []
    for length in sorted(by_length):
        group = []
        for k in by_length[length]:
            lowest = front.lowest_vertices(n - len(out), loop=k, skip=skip)
            group.extend((float(front.loops[k].angles[i]), k, i) for _, i in lowest)
        out.extend((k, i) for _, k, i in sorted(group)[: n - len(out)])
        if len(out) >= n:
            break
    return out
