"""DXF drawings (ezdxf): closed contours of the modelspace as a domain at a target size.

Contours: closed LWPOLYLINE and POLYLINE (straight segments and bulge arcs), CIRCLE, closed
SPLINE, and chains of LINE, ARC and open SPLINE whose ends meet (within 1e-9 of the drawing's
extent). Each contour is a list of
*pieces* — a segment, or an arc given by its centre, radius, start angle and signed sweep — so
arcs are discretised on the exact circle: every piece gets ``round(length / h)`` segments, ``h``
the size or, on an arc, the curvature's local size (:class:`freemesh.geom.discretise.Sizing`),
an arc at least one per 45 degrees (a circle at least eight), one more on the best-suited piece
when the total is odd (:func:`freemesh.geom.discretise.made_even`); piece ends (corners) are
nodes. The contour of largest area is the outer ring, every other must lie inside it (a hole);
crossing contours are refused by :func:`freemesh.geom.domain.parse_domain`. A spline is
flattened by ezdxf to within :data:`SPLINE_TOLERANCE` of the extent and its nodes placed at
equal arc length along that path (its curvature estimated from the path's turning). Other
entities are ignored (refused when they are all there is). Failures are one-line
:class:`~freemesh.errors.DomainError`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from freemesh.errors import DomainError, one_line
from freemesh.geom import planar
from freemesh.geom.discretise import Sizing, as_sizing, curve_counts, made_even
from freemesh.geom.domain import Domain, parse_domain

#: (x0, y0, x1, y1, cx, cy, start angle, sweep, radius, path): radius 0 for a segment or a
#: spline, whose ``path`` is its flattened points (an ``(m, 2)`` array; None otherwise).
Piece = tuple[float, float, float, float, float, float, float, float, float, np.ndarray | None]

#: A spline is flattened to within this fraction of the drawing's extent before it is
#: discretised along its length (the nodes then lie within that of the exact curve).
SPLINE_TOLERANCE = 1e-5


def load_dxf(path: str | Path, size: float | Sizing) -> Domain:
    """The drawing's closed contours as a :class:`Domain` at about ``size`` (module docstring)."""
    p = Path(path)
    rings = _discretise(read_contours(p), size)
    areas = [abs(planar.signed_area(r)) for r in rings]
    outer = int(np.argmax(areas))
    holes = [r.tolist() for k, r in enumerate(rings) if k != outer]
    return parse_domain(
        {"name": p.stem, "outer": rings[outer].tolist(), "holes": holes}, odd_boundary="error"
    )


def read_contours(p: Path) -> list[list[Piece]]:
    """The drawing's closed contours, each a list of pieces end to end."""
    import ezdxf

    if not p.is_file():
        raise DomainError(f"cannot read '{p}': no such file")
    try:
        doc = ezdxf.readfile(str(p))
    except Exception as exc:  # ezdxf: DXFStructureError, IOError, UnicodeDecodeError, ...
        raise DomainError(f"cannot read DXF file '{p}': {one_line(exc)}") from None
    contours, loose, splines = [], [], []
    for e in doc.modelspace():
        kind = e.dxftype()
        if kind == "LWPOLYLINE" and e.closed:
            contours.append(_polyline([(x, y, b) for x, y, *_, b in e.get_points("xyseb")]))
        elif kind == "POLYLINE" and e.is_closed:
            pts = [(v.dxf.location.x, v.dxf.location.y, v.dxf.bulge) for v in e.vertices]
            contours.append(_polyline(pts))
        elif kind == "CIRCLE":
            c, r = e.dxf.center, e.dxf.radius
            contours.append([(c.x + r, c.y, c.x + r, c.y, c.x, c.y, 0.0, 2 * math.pi, r, None)])
        elif kind in ("LINE", "ARC"):
            loose.append(_line_or_arc(e))
        elif kind == "SPLINE":
            splines.append(e)
    if splines:
        import ezdxf.path

        paths = [ezdxf.path.make_path(e) for e in splines]
        box = np.array([(v.x, v.y) for q in paths for v in q.control_vertices()])
        extent = float(np.ptp(box, axis=0).max()) if len(box) else 0.0
        if not extent > 0.0:
            raise DomainError(f"DXF file '{p}': its splines have no extent")
        for e, q in zip(splines, paths, strict=True):
            pc = _spline(q, SPLINE_TOLERANCE * extent, bool(e.closed))
            if math.hypot(pc[2] - pc[0], pc[3] - pc[1]) <= 1e-9 * extent:
                contours.append([pc])
            else:
                loose.append(pc)
    contours += _chains(loose, p)
    if not contours:
        raise DomainError(
            f"DXF file '{p}' has no closed contour (closed polylines, circles, "
            "or lines and arcs that meet)"
        )
    return contours


def _polyline(points: list[tuple[float, float, float]]) -> list[Piece]:
    pieces = []
    for i, (x0, y0, b) in enumerate(points):
        x1, y1, _ = points[(i + 1) % len(points)]
        pieces.append(_bulge_piece(x0, y0, x1, y1, b))
    return pieces


def _bulge_piece(x0: float, y0: float, x1: float, y1: float, bulge: float) -> Piece:
    """A segment, or the arc of ``bulge`` (tan of a quarter of its signed sweep)."""
    if abs(bulge) < 1e-12:
        return (x0, y0, x1, y1, 0.0, 0.0, 0.0, 0.0, 0.0, None)
    sweep = 4.0 * math.atan(bulge)
    vx, vy = x1 - x0, y1 - y0
    chord = math.hypot(vx, vy)
    d = 0.5 * chord / math.tan(0.5 * sweep)
    cx, cy = 0.5 * (x0 + x1) - vy / chord * d, 0.5 * (y0 + y1) + vx / chord * d
    radius = 0.5 * chord / abs(math.sin(0.5 * sweep))
    return (x0, y0, x1, y1, cx, cy, math.atan2(y0 - cy, x0 - cx), sweep, radius, None)


def _line_or_arc(e) -> Piece:
    if e.dxftype() == "LINE":
        a, b = e.dxf.start, e.dxf.end
        return (a.x, a.y, b.x, b.y, 0.0, 0.0, 0.0, 0.0, 0.0, None)
    c, r = e.dxf.center, e.dxf.radius
    a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
    sweep = (a1 - a0) % (2 * math.pi) or 2 * math.pi
    return (
        c.x + r * math.cos(a0),
        c.y + r * math.sin(a0),
        c.x + r * math.cos(a1),
        c.y + r * math.sin(a1),
        c.x,
        c.y,
        a0,
        sweep,
        r,
        None,
    )


def _reversed(pc: Piece) -> Piece:
    x0, y0, x1, y1, cx, cy, a0, sweep, r, path = pc
    return (x1, y1, x0, y0, cx, cy, a0 + sweep, -sweep, r, None if path is None else path[::-1])


def _spline(path, tolerance: float, closed: bool) -> Piece:
    """A SPLINE's ezdxf path as a piece through its points flattened to within ``tolerance``
    (a spline flagged closed whose path stops short is closed by its chord)."""
    pts = np.array([(v.x, v.y) for v in path.flattening(tolerance)])
    if closed and (pts[-1] != pts[0]).any():
        pts = np.vstack([pts, pts[:1]])
    (x0, y0), (x1, y1) = pts[0], pts[-1]
    return (float(x0), float(y0), float(x1), float(y1), 0.0, 0.0, 0.0, 0.0, 0.0, pts)


def _path_curvature(path: np.ndarray) -> float:
    """The largest turning of the path's tangent per length (its curvature, about)."""
    d = np.diff(path, axis=0)
    if len(d) < 2:
        return 0.0
    ds = np.linalg.norm(d, axis=1)
    turn = np.abs(np.arctan2(d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0], (d[:-1] * d[1:]).sum(1)))
    return float((turn / np.maximum(0.5 * (ds[:-1] + ds[1:]), 1e-300)).max())


def _along(path: np.ndarray, n: int) -> np.ndarray:
    """``n`` points along ``path`` at equal arc length, from its start (its end excluded)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    t = np.arange(n) / n * s[-1]
    return np.c_[np.interp(t, s, path[:, 0]), np.interp(t, s, path[:, 1])]


def _piece_length(pc: Piece) -> float:
    if pc[9] is not None:
        return float(np.linalg.norm(np.diff(pc[9], axis=0), axis=1).sum())
    return abs(pc[7]) * pc[8] if pc[8] else math.hypot(pc[2] - pc[0], pc[3] - pc[1])


def _chains(pieces: list[Piece], p: Path) -> list[list[Piece]]:
    """LINEs and ARCs joined end to end into closed contours (either direction)."""
    if not pieces:
        return []
    ends = np.array([[pc[0], pc[1], pc[2], pc[3]] for pc in pieces])
    tol = 1e-9 * max(float(np.ptp(ends.reshape(-1, 2), axis=0).max()), 1.0)
    left, out = list(pieces), []
    while left:
        chain = [left.pop(0)]
        while math.hypot(chain[-1][2] - chain[0][0], chain[-1][3] - chain[0][1]) > tol:
            x, y = chain[-1][2], chain[-1][3]
            for k, pc in enumerate(left):
                if math.hypot(pc[0] - x, pc[1] - y) <= tol:
                    chain.append(left.pop(k))
                    break
                if math.hypot(pc[2] - x, pc[3] - y) <= tol:
                    chain.append(_reversed(left.pop(k)))
                    break
            else:
                raise DomainError(
                    f"DXF file '{p}': lines and arcs from ({chain[0][0]:g}, {chain[0][1]:g}) "
                    f"do not close into a contour (open end at ({x:g}, {y:g}))"
                )
        out.append(chain)
    return out


def _discretise(contours: list[list[Piece]], size: float | Sizing) -> list[np.ndarray]:
    sizing = as_sizing(size)
    flat = [pc for c in contours for pc in c]
    lengths = np.array([_piece_length(pc) for pc in flat])
    # An arc at least one segment per 45 degrees; a closed spline at least three.
    low = np.array(
        [
            max(1, math.ceil(abs(pc[7]) / (math.pi / 4) - 1e-9))
            if pc[8]
            else 3
            if pc[9] is not None and pc[:2] == pc[2:4]
            else 1
            for pc in flat
        ]
    )
    curvature = np.array(
        [
            1.0 / pc[8] if pc[8] else _path_curvature(pc[9]) if pc[9] is not None else 0.0
            for pc in flat
        ]
    )
    counts = curve_counts(lengths, curvature, sizing, low)
    counts = made_even(counts, lengths, sizing.local(curvature))
    rings, at = [], 0
    for c in contours:
        pts = []
        for pc in c:
            n = int(counts[at])
            at += 1
            t = np.arange(n) / n
            if pc[9] is not None:
                pts.append(_along(pc[9], n))
            elif pc[8]:
                a = pc[6] + t * pc[7]
                pts.append(np.c_[pc[4] + pc[8] * np.cos(a), pc[5] + pc[8] * np.sin(a)])
            else:
                pts.append(np.c_[pc[0] + t * (pc[2] - pc[0]), pc[1] + t * (pc[3] - pc[1])])
        rings.append(np.concatenate(pts))
    return rings
