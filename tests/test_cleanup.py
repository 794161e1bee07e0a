"""Topological clean-up: hand-made defects removed, boundary and validity kept, golden counts;
its compiled kernels against the numpy formulas, the compiled smoothing against the former
vectorised one, and the search's tables grown and compacted without changing the result."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from test_mesher import check_mesh

from freemesh.assess.metrics import mesh_quality, singularity
from freemesh.extraction import cleanup
from freemesh.extraction.cleanup import (
    clean_up,
    ideal_valence,
    node_costs,
    valence_cost,
)
from freemesh.extraction.mesher import MesherConfig, mesh_domain
from freemesh.extraction.policy import load_shipped_policy
from freemesh.extraction.smoothing import smooth
from freemesh.geom.compiled import quad_convex, quad_quality
from freemesh.geom.domain import parse_domain
from freemesh.geom.mesh import Mesh, boundary_node_mask, mesh_edges
from freemesh.geom.planar import convex_mask
from freemesh.geom.quality import element_quality
from freemesh.io.domain_files import load_domain

DOMAINS = Path(__file__).resolve().parents[1] / "domains"


def grid(n: int) -> tuple[np.ndarray, list[list[int]]]:
    """An n x n grid of unit squares: node ``i + (n+1) j`` at ``(i, j)``, quads CCW."""
    nodes = np.array([(i, j) for j in range(n + 1) for i in range(n + 1)], dtype=float)
    k = n + 1
    quads = [
        [i + k * j, i + 1 + k * j, i + 1 + k * (j + 1), i + k * (j + 1)]
        for j in range(n)
        for i in range(n)
    ]
    return nodes, quads


def test_node_cost_by_hand():
    # d = 0, 1, 2, 3 edges off the ideal: 0, 1+1, 4+1, 9+1
    np.testing.assert_array_equal(node_costs([4, 3, 6, 1], [4, 4, 4, 4]), [0, 2, 5, 10])


def test_ideal_valence_on_the_boundary_by_hand():
    nodes, quads = grid(2)
    q = np.array(quads)
    on = boundary_node_mask(len(nodes), q)
    assert on.sum() == 8 and not on[4]  # the centre is the only inside node
    ideal = ideal_valence(nodes, q, on)
    # corners (90 degrees) 2, side midpoints (180) 3, the centre 4
    np.testing.assert_array_equal(ideal, [2, 3, 2, 3, 4, 3, 2, 3, 2])


def test_a_regular_grid_is_left_alone():
    nodes, quads = grid(4)
    mesh = Mesh(nodes, quads)
    out = clean_up(mesh)
    assert valence_cost(mesh) == 0
    assert out.meta["cleanup"]["cost_before"] == out.meta["cleanup"]["cost_after"] == 0
    np.testing.assert_array_equal(out.quads, mesh.quads)
    np.testing.assert_allclose(out.nodes, mesh.nodes, atol=1e-12)


def test_a_doublet_is_removed():
    # The centre quad of a 3 x 3 grid split by a node n on its diagonal 5-10: n has two quads,
    # 5 and 10 one edge too many.
    nodes, quads = grid(3)
    nodes = np.vstack([nodes, [1.4, 1.6]])  # node 16, left of the diagonal 5 -> 10
    n = 16
    centre = quads.index([5, 6, 10, 9])
    quads[centre : centre + 1] = [[5, 6, 10, n], [5, n, 10, 9]]
    mesh = Mesh(nodes, quads)
    assert singularity(mesh) == 1 + 2  # n (2 edges), 5 and 10 (5 edges)
    out = clean_up(mesh)
    # Merging the two quads, or collapsing one of them onto n's inside neighbour, gives the grid.
    ops = out.meta["cleanup"]
    assert ops["doublets"] + ops["collapses"] == 1 and ops["rotations"] == 0
    assert len(out.quads) == 9 and len(out.nodes) == 16
    assert singularity(out) == 0 and valence_cost(out) == 0


def test_a_split_node_is_collapsed_back():
    # The centre node v = 12 of a 4 x 4 grid split into a (below) and c (above) with a new quad
    # a e c w between them: a and c have 3 edges, e and w have 5.
    nodes, quads = grid(4)
    v, e, w, n_ = 12, 13, 11, 17
    a, c = v, len(nodes)
    nodes = np.vstack([nodes, [2.0, 2.25]])
    nodes[a] = [2.0, 1.75]
    quads = [[c if (x == v and n_ in q) else x for x in q] for q in quads]
    quads.append([a, e, c, w])
    mesh = Mesh(nodes, quads)
    assert singularity(mesh) == 4
    assert valence_cost(mesh) == 4 * 2  # four nodes one edge off: 1 + 1 each
    out = clean_up(mesh)
    assert out.meta["cleanup"]["collapses"] == 1
    assert len(out.quads) == 16 and singularity(out) == 0 and valence_cost(out) == 0
    # c, the last node, is dropped; the merged node sits where v was and the grid is back.
    grid_nodes, grid_quads = grid(4)
    np.testing.assert_allclose(out.nodes, grid_nodes, atol=1e-9)
    assert sorted(map(sorted, out.quads.tolist())) == sorted(map(sorted, grid_quads))


def test_meshes_with_triangles_are_returned_as_they_are():
    nodes, quads = grid(2)
    nodes = np.vstack([nodes, [1.0, 2.5]])
    mesh = Mesh(nodes, quads, triangles=[[8, 7, 9]])  # a triangle on top of the grid
    assert clean_up(mesh) is mesh


def _check_cleaned(raw: Mesh, out: Mesh, domain) -> None:
    check_mesh(out, domain)  # all-quad, strictly convex, exact area, boundary points kept
    assert valence_cost(raw) == out.meta["cleanup"]["cost_before"]
    assert valence_cost(out) == out.meta["cleanup"]["cost_after"] <= valence_cost(raw)

    # The boundary, as a set of edges between coordinates, is the same.
    def boundary_edges(m: Mesh) -> set:
        q = m.quads
        sides = np.sort(np.stack([q.ravel(), np.roll(q, -1, axis=1).ravel()], 1), 1)
        edges, counts = np.unique(sides, axis=0, return_counts=True)
        assert counts.max() <= 2  # every edge between at most two quads
        pts = m.nodes[edges[counts == 1]]
        return {tuple(sorted(map(tuple, e.tolist()))) for e in pts}

    assert boundary_edges(out) == boundary_edges(raw)


@st.composite
def split_grids(draw) -> tuple[Mesh, object]:
    """A jittered n x n grid with some inside nodes, none next to another, split in two along y
    or x as in the hand case above (two 3-edged and two 5-edged nodes each)."""
    n = draw(st.integers(3, 9))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    nodes, quads = grid(n)
    k = n + 1
    inside = [i + k * j for j in range(1, n) for i in range(1, n)]
    nodes[inside] += rng.uniform(-0.12, 0.12, (len(inside), 2))
    nodes = list(nodes)
    blocked: set[int] = set()
    for v in rng.permutation(inside)[: draw(st.integers(0, n))]:
        v = int(v)
        if v in blocked:
            continue
        blocked |= {v + di + k * dj for di in (-1, 0, 1) for dj in (-1, 0, 1)}
        up = rng.random() < 0.5
        step = np.array([0.0, 0.2]) if up else np.array([0.2, 0.0])
        far, (a0, a1) = (v + k, (v - 1, v + 1)) if up else (v + 1, (v - k, v + k))
        c = len(nodes)
        nodes.append(nodes[v] + step)
        nodes[v] = nodes[v] - step
        # The quads on c's side take c; the new quad v, a, c, a' is counter-clockwise.
        quads = [[c if (x == v and far in q) else x for x in q] for q in quads]
        quads.append([v, a1, c, a0] if up else [v, a0, c, a1])
    mesh = Mesh(np.array(nodes), quads)
    assume(mesh_quality(mesh)["non_convex_quads"] == 0)
    return mesh, parse_domain(grid_ring(n).tolist())


def grid_ring(n: int) -> np.ndarray:
    return np.array(
        [(i, 0) for i in range(n)]
        + [(n, j) for j in range(n)]
        + [(n - i, n) for i in range(n)]
        + [(0, n - j) for j in range(n)],
        dtype=float,
    )


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(split_grids())
def test_clean_up_keeps_every_invariant_on_random_split_grids(case):
    mesh, domain = case
    out = clean_up(mesh)
    _check_cleaned(mesh, out, domain)
    assert singularity(out) == 0  # every split is undone, whatever its neighbours


@pytest.mark.parametrize(
    "name, golden",
    [
        # singularity and cost before, then after, on one pass of the shipped policy
        # (they change when a new policy ships: its meshes are what the clean-up is given)
        ("bracket", (9, 28, 8, 20)),
        ("plate_hole", (21, 58, 7, 16)),
        ("pentagon", (5, 10, 3, 6)),
        ("bottleneck", (8, 16, 0, 0)),
        ("wedge", (3, 12, 2, 8)),
        ("uneven", (7, 16, 3, 8)),
    ],
)
def test_golden_counts_with_the_shipped_policy(name, golden):
    domain = load_domain(DOMAINS / f"{name}.json")
    raw = mesh_domain(domain, load_shipped_policy())
    out = clean_up(raw)
    _check_cleaned(raw, out, domain)
    got = (singularity(raw), valence_cost(raw), singularity(out), valence_cost(out))
    print(name, got, out.meta["cleanup"])
    assert got == golden
    q_raw, q_out = mesh_quality(raw), mesh_quality(out)
    # The pentagon (issue-18 policy): the clean-up lowers its valence cost 14 -> 6 (7 irregular
    # nodes -> 3) at 0.0128 of element quality (0.9388 -> 0.9260), over the general allowance.
    # Uneven (issue-20 policy): 7 irregular nodes -> 3 at 0.0265 (0.8826 -> 0.8561).
    allowed = {"pentagon": 0.013, "uneven": 0.027}.get(name, 0.01)
    assert q_out["element_quality"] >= q_raw["element_quality"] - allowed
    again = clean_up(raw)
    np.testing.assert_array_equal(again.quads, out.quads)
    np.testing.assert_array_equal(again.nodes, out.nodes)


# ---------------------------------------------------------------------------------------------
# The compiled kernels


def test_quad_kernels_are_the_numpy_formulas():
    rng = np.random.default_rng(7)
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    quads = np.concatenate(
        [
            square + rng.normal(0, 0.15, (400, 4, 2)),  # mostly convex
            rng.uniform(-1, 1, (400, 4, 2)),  # reflex, inverted, crossed
            np.repeat(square[None], 1, 0)[:, [0, 0, 2, 3]],  # a repeated corner
            square[None, ::-1],  # clockwise
        ]
    )
    eta = element_quality(quads)
    for min_sine in (0.0, 0.2):
        mask = convex_mask(quads, min_sine)
        got = [quad_convex(*q.ravel(), min_sine) for q in quads]
        np.testing.assert_array_equal(got, mask)
    got = np.array([quad_quality(*q.ravel()) for q in quads])
    np.testing.assert_allclose(got, eta, rtol=0, atol=1e-13)
    assert (got > 0).sum() > 300 and (got == 0).sum() > 100


def _reference_smooth(nodes, quads, fixed, method, iterations, relax=0.8, min_sine=0.02):
    """The vectorised numpy smoothing the compiled one replaced, as it was, with the later
    guard: a quad already below the sine floor may not stop being strictly convex."""
    x = np.array(nodes, dtype=np.float64)
    n = len(x)
    edges, _ = mesh_edges(quads)
    deg = np.bincount(edges.ravel(), minlength=n).astype(np.float64)
    free = ~np.asarray(fixed, dtype=bool) & (deg > 0)
    node_of = quads.ravel()
    order = np.argsort(node_of, kind="stable")
    quad_of = (np.arange(len(node_of)) // 4)[order]
    used, starts = np.unique(node_of[order], return_index=True)
    a, b = edges[:, 0], edges[:, 1]
    q_old = element_quality(x[quads]) if method == "smart" else None
    for _ in range(iterations):
        sx = np.bincount(a, weights=x[b, 0], minlength=n) + np.bincount(
            b, weights=x[a, 0], minlength=n
        )
        sy = np.bincount(a, weights=x[b, 1], minlength=n) + np.bincount(
            b, weights=x[a, 1], minlength=n
        )
        target = np.stack([sx, sy], axis=1) / np.maximum(deg, 1.0)[:, None]
        trial = x.copy()
        trial[free] = (1.0 - relax) * x[free] + relax * target[free]
        if method == "smart":
            q_new = element_quality(trial[quads])
            worst_old = np.minimum.reduceat(q_old[quad_of], starts)
            worst_new = np.minimum.reduceat(q_new[quad_of], starts)
            keep = used[worst_new < worst_old - 1e-12]
            trial[keep] = x[keep]
        was_ok = convex_mask(x[quads], min_sine)
        was_convex = convex_mask(x[quads], 0.0)
        for _ in range(8):
            below = ~convex_mask(trial[quads], min_sine)
            bad = below & (was_ok | (was_convex & ~convex_mask(trial[quads], 0.0)))
            if not bad.any():
                break
            back = np.unique(quads[bad].ravel())
            trial[back] = x[back]
        else:
            trial = x
        if np.array_equal(trial, x):
            break
        x = trial
        if method == "smart":
            q_old = element_quality(x[quads])
    return x


@pytest.mark.parametrize("name", ["bracket", "uneven"])
def test_compiled_smoothing_gives_the_former_positions(name):
    raw = mesh_domain(
        load_domain(DOMAINS / f"{name}.json"), load_shipped_policy(), MesherConfig(smoothing="none")
    )
    fixed = boundary_node_mask(len(raw.nodes), raw.quads)
    nodes, quads = grid(12)
    rng = np.random.default_rng(3)
    inside = ~boundary_node_mask(len(nodes), np.array(quads))
    nodes[inside] += rng.uniform(-0.45, 0.45, (int(inside.sum()), 2))
    jittered = Mesh(nodes, quads)
    put_back = False
    for mesh, fix in [(raw, fixed), (jittered, ~inside)]:
        # A large min_sine makes the sweeps put nodes back (0.02 is the default).
        for method, iterations, min_sine in [
            ("laplacian", 30, 0.02),
            ("laplacian", 300, 0.02),
            ("laplacian", 30, 0.7),
            ("smart", 20, 0.02),
            ("smart", 20, 0.7),
        ]:
            args = (mesh.nodes, mesh.quads, fix, method, iterations)
            got = smooth(*args, min_sine=min_sine)
            want = _reference_smooth(*args, min_sine=min_sine)
            if method == "laplacian":  # the same sums in the same order: the same bits
                np.testing.assert_array_equal(got, want)
                free = _reference_smooth(*args, min_sine=-10.0)  # nothing is ever put back
                put_back |= not np.array_equal(got, free)
            else:  # the quality is summed in another order: equal to rounding
                np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
            was = convex_mask(mesh.nodes[mesh.quads], min_sine)
            assert convex_mask(got[mesh.quads], min_sine)[was].all()
            was = convex_mask(mesh.nodes[mesh.quads], 0.0)
            assert convex_mask(got[mesh.quads], 0.0)[was].all()
            np.testing.assert_array_equal(got[fix], mesh.nodes[fix])
    assert put_back


def test_tiny_tables_are_grown_and_compacted_to_the_same_mesh(monkeypatch):
    domain = load_domain(DOMAINS / "uneven.json")
    raw = mesh_domain(domain, load_shipped_policy())
    want = clean_up(raw)
    made = []
    state = cleanup._state

    def counted(*args):
        made.append(args[-1][:])
        return state(*args)

    # Two rows kept free (compaction between almost every two nodes), and the quad table, the
    # incidence width and the change list all too small at first: each is doubled in turn.
    monkeypatch.setattr(cleanup, "_initial_sizes", lambda q, n, most: (2, q + 2, most, 4))
    monkeypatch.setattr(cleanup, "_state", counted)
    got = clean_up(raw)
    assert len(made) > 3 and len({tuple(m) for m in made}) == len(made)
    np.testing.assert_array_equal(got.quads, want.quads)
    np.testing.assert_array_equal(got.nodes, want.nodes)
    strip = lambda m: {k: v for k, v in m.meta["cleanup"].items() if k != "seconds"}  # noqa: E731
    assert strip(got) == strip(want)
