"""Planar geometry kernels over numpy arrays.

Conventions, stated once for the whole package:

* Points are ``float64`` arrays of shape ``(..., 2)`` in y-up axes.
* A ring is an ``(n, 2)`` array of distinct consecutive vertices; the closing edge from the last
  vertex back to the first is implicit (the first point is never repeated at the end).
* A counter-clockwise (CCW) ring has positive signed area; its interior lies to the *left* of
  every edge. Outer boundaries and fronts are CCW, holes are clockwise.
* Segments are given by their endpoints ``a`` and ``b`` as separate ``(..., 2)`` arrays.

Every function is pure: arrays in, arrays out, nothing is modified in place.
"""

from __future__ import annotations

import numpy as np

from freemesh.geom.compiled import kernel
from freemesh.geom.compiled import quad_convex as _quad_convex

TWO_PI = 2.0 * np.pi


def cross2(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z-component of the cross product of 2D vectors, broadcast over leading axes."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def signed_area(ring: np.ndarray) -> float:
    """Shoelace area of a ring: positive when CCW."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_areas(polys: np.ndarray) -> np.ndarray:
    """Signed areas of a batch of polygons with the same vertex count, shape ``(m, k, 2)``."""
    x, y = polys[..., 0], polys[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)


def interior_angles(ring: np.ndarray, following: np.ndarray | None = None) -> np.ndarray:
    """Interior angle (radians, in ``(0, 2*pi]``) at every vertex of a CCW ring.

    The angle at vertex ``i`` is swept counter-clockwise from the edge towards ``i+1`` to the edge
    towards ``i-1``, which is the side the interior lies on. A vertex whose two neighbours lie in
    the same direction (the far end of a slit walked twice) gets ``2*pi``: the region surrounds it.
    ``following`` may pass ``ring`` rolled by one (``ring[i+1]`` at ``i``) when it is at hand.
    """
    if following is None:
        following = np.concatenate((ring[1:], ring[:1]))
    nxt = following - ring
    prv = -np.concatenate((nxt[-1:], nxt[:-1]))  # from each vertex back to its predecessor
    nx, ny, px, py = nxt[:, 0], nxt[:, 1], prv[:, 0], prv[:, 1]
    ang = np.arctan2(nx * py - ny * px, nx * px + ny * py)
    ang[ang <= 0.0] += TWO_PI
    return ang


def corner_angles(polys: np.ndarray) -> np.ndarray:
    """Interior angles in degrees at the corners of CCW polygons, shape ``(m, k, 2)`` -> ``(m, k)``.

    Unlike :func:`interior_angles` a reflex corner of a CCW polygon reads above 180 and a corner
    of an inverted (clockwise) polygon reads as the reflex complement, so both are detectable.
    """
    nxt = np.roll(polys, -1, axis=-2) - polys
    prv = np.roll(polys, 1, axis=-2) - polys
    ang = np.arctan2(cross2(nxt, prv), np.sum(nxt * prv, axis=-1))
    ang = np.where(ang < 0.0, ang + TWO_PI, ang)
    return np.degrees(ang)


def segments_cross(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, eps: float = 0.0
) -> np.ndarray:
    """Whether segment ``ab`` meets segment ``cd`` (broadcast), touching and overlap included.

    ``eps`` is an absolute tolerance on the orientation tests (in squared length units): with
    ``eps > 0`` near-touching counts as meeting. Callers exclude pairs that legitimately share an
    endpoint before calling.
    """
    ab = b - a
    cd = d - c
    o1 = cross2(ab, c - a)
    o2 = cross2(ab, d - a)
    o3 = cross2(cd, a - c)
    o4 = cross2(cd, b - c)
    # A proper crossing also needs the bounding boxes to overlap: for two collinear segments
    # the orientation signs are rounding noise and may "cross" far apart.
    boxes = np.all(
        (np.minimum(a, b) <= np.maximum(c, d)) & (np.minimum(c, d) <= np.maximum(a, b)), axis=-1
    )
    proper = (
        (((o1 > eps) & (o2 < -eps)) | ((o1 < -eps) & (o2 > eps)))
        & (((o3 > eps) & (o4 < -eps)) | ((o3 < -eps) & (o4 > eps)))
        & boxes
    )
    # Touching / collinear cases: an endpoint of one lies on the other segment.
    on = (
        _on_segment(a, b, c, o1, eps)
        | _on_segment(a, b, d, o2, eps)
        | _on_segment(c, d, a, o3, eps)
        | _on_segment(c, d, b, o4, eps)
    )
    return proper | on


def _on_segment(a: np.ndarray, b: np.ndarray, p: np.ndarray, orient: np.ndarray, eps: float):
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    tol = np.sqrt(eps) if eps > 0 else 0.0
    inside = np.all((p >= lo - tol) & (p <= hi + tol), axis=-1)
    return (np.abs(orient) <= eps) & inside


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distance from points ``p`` to segments ``ab`` (broadcast)."""
    ab = b - a
    ap = p - a
    denom = np.sum(ab * ab, axis=-1)
    t = np.where(denom > 0.0, np.sum(ap * ab, axis=-1) / np.where(denom > 0, denom, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def points_in_ring(points: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """Crossing-number test: which of ``points`` (m, 2) lie strictly inside ``ring`` (n, 2).

    Points exactly on the boundary may go either way; callers that care test distance too.
    Edges walked twice (a slit) cancel out, as they should.
    """
    pts = np.atleast_2d(points)
    a = ring
    b = np.roll(ring, -1, axis=0)
    py = pts[:, 1][:, None]
    px = pts[:, 0][:, None]
    ay, by = a[:, 1][None, :], b[:, 1][None, :]
    straddle = (ay > py) != (by > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = a[:, 0][None, :] + (py - ay) * (b[:, 0] - a[:, 0])[None, :] / (by - ay)
    hits = straddle & (x_at > px)
    return (np.count_nonzero(hits, axis=1) % 2) == 1


def ring_self_crossings(ring: np.ndarray, closed: bool = True) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, ``i < j``, of non-adjacent edges of a ring that meet (touch or cross).

    Edge ``i`` runs from vertex ``i`` to vertex ``i+1``. Cost is O(n^2) but vectorised in blocks,
    which is fine for boundaries of a few thousand points.
    """
    n = len(ring)
    a = ring
    b = np.roll(ring, -1, axis=0) if closed else ring[1:]
    m = len(b)
    a = a[:m]
    found: list[tuple[int, int]] = []
    block = 512
    idx = np.arange(m)
    for s in range(0, m, block):
        ii = idx[s : s + block]
        hit = segments_cross(a[ii, None], b[ii, None], a[None, :], b[None, :])
        jj = idx[None, :]
        adjacent = (np.abs(ii[:, None] - jj) <= 1) | (
            closed & (((ii[:, None] == 0) & (jj == n - 1)) | ((ii[:, None] == n - 1) & (jj == 0)))
        )
        hit &= ~adjacent & (jj > ii[:, None])
        for i, j in zip(*np.nonzero(hit), strict=True):
            found.append((int(ii[i]), int(j)))
    # Adjacent edges only meet at their shared vertex unless they fold back onto each other.
    for i in range(m if closed else m - 1):
        j = (i + 1) % n
        u = b[i] - a[i]
        v = b[j % m] - a[j % m]
        if abs(cross2(u, v)) <= 1e-14 * (np.dot(u, u) + np.dot(v, v)) and np.dot(u, v) < 0:
            found.append((min(i, j), max(i, j)))
    return sorted(set(found))


def ring_crossings(ring_a: np.ndarray, ring_b: np.ndarray) -> list[tuple[int, int]]:
    """Pairs ``(i, j)`` where edge ``i`` of ``ring_a`` meets edge ``j`` of ``ring_b``."""
    a0, a1 = ring_a, np.roll(ring_a, -1, axis=0)
    b0, b1 = ring_b, np.roll(ring_b, -1, axis=0)
    hit = segments_cross(a0[:, None], a1[:, None], b0[None, :], b1[None, :])
    return [(int(i), int(j)) for i, j in zip(*np.nonzero(hit), strict=True)]


def convex_mask(polys: np.ndarray, min_sine: float = 0.0) -> np.ndarray:
    """Per polygon of ``(m, k, 2)``: every corner turns left with sine above ``min_sine``.

    ``min_sine = 0`` is plain strict convexity of a CCW polygon; a reflex, collapsed or
    clockwise corner fails. The one owner of the convexity test (:func:`quad_convex` is its
    scalar twin for the mesher's inner loop).
    """
    e = np.roll(polys, -1, axis=-2) - polys
    prev = np.roll(e, 1, axis=-2)
    cross = cross2(prev, e)
    norms = np.linalg.norm(prev, axis=-1) * np.linalg.norm(e, axis=-1)
    return np.all(cross > min_sine * norms, axis=-1)


@kernel
def quad_convex(quad: np.ndarray, min_sine: float = 0.0) -> bool:
    """:func:`convex_mask` of one ``(4, 2)`` quad, compiled (the mesher's inner loop)."""
    q = quad
    return _quad_convex(
        q[0, 0], q[0, 1], q[1, 0], q[1, 1], q[2, 0], q[2, 1], q[3, 0], q[3, 1], min_sine
    )
