"""DXF drawings (ezdxf): closed contours of the modelspace as a domain at a target size.

Contours: closed LWPOLYLINE and POLYLINE (straight segments and bulge arcs), CIRCLE, and chains
of LINE and ARC whose ends meet (within 1e-9 of the drawing's extent). Each contour is a list of
*pieces* — a segment, or an arc given by its centre, radius, start angle and signed sweep — so
arcs are discretised on the exact circle: every piece gets ``round(length / size)`` segments, an
arc at least one per 45 degrees (a circle at least eight), one more on the best-suited piece when
the total is odd (:func:`freemesh.geom.discretise.segment_counts`); piece ends (corners) are
nodes. The contour of largest area is the outer ring, every other must lie inside it (a hole);
crossing contours are refused by :func:`freemesh.geom.domain.parse_domain`. SPLINE and other
entities are not read yet (refused when they are all there is). Failures are one-line
:class:`~freemesh.errors.DomainError`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from freemesh.errors import DomainError, one_line
from freemesh.geom import planar
from freemesh.geom.discretise import segment_counts
from freemesh.geom.domain import Domain, parse_domain

#: (x0, y0, x1, y1, cx, cy, start angle, sweep, radius); radius 0 for a segment.
Piece = tuple[float, float, float, float, float, float, float, float, float]


def load_dxf(path: str | Path, size: float) -> Domain:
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
    contours, loose = [], []
    for e in doc.modelspace():
        kind = e.dxftype()
        if kind == "LWPOLYLINE" and e.closed:
            contours.append(_polyline([(x, y, b) for x, y, *_, b in e.get_points("xyseb")]))
        elif kind == "POLYLINE" and e.is_closed:
            pts = [(v.dxf.location.x, v.dxf.location.y, v.dxf.bulge) for v in e.vertices]
            contours.append(_polyline(pts))
        elif kind == "CIRCLE":
            c, r = e.dxf.center, e.dxf.radius
            contours.append([(c.x + r, c.y, c.x + r, c.y, c.x, c.y, 0.0, 2 * math.pi, r)])
        elif kind in ("LINE", "ARC"):
            loose.append(_line_or_arc(e))
    contours += _chains(loose, p)
    if not contours:
        raise DomainError(f"DXF file '{p}' has no closed contour (closed polylines, circles, "
                          "or lines and arcs that meet)")  # fmt: skip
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
        return (x0, y0, x1, y1, 0.0, 0.0, 0.0, 0.0, 0.0)
    sweep = 4.0 * math.atan(bulge)
    vx, vy = x1 - x0, y1 - y0
    chord = math.hypot(vx, vy)
    d = 0.5 * chord / math.tan(0.5 * sweep)
    cx, cy = 0.5 * (x0 + x1) - vy / chord * d, 0.5 * (y0 + y1) + vx / chord * d
    radius = 0.5 * chord / abs(math.sin(0.5 * sweep))
    return (x0, y0, x1, y1, cx, cy, math.atan2(y0 - cy, x0 - cx), sweep, radius)


def _line_or_arc(e) -> Piece:
    if e.dxftype() == "LINE":
        a, b = e.dxf.start, e.dxf.end
        return (a.x, a.y, b.x, b.y, 0.0, 0.0, 0.0, 0.0, 0.0)
    c, r = e.dxf.center, e.dxf.radius
    a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
    sweep = (a1 - a0) % (2 * math.pi) or 2 * math.pi
    return (c.x + r * math.cos(a0), c.y + r * math.sin(a0), c.x + r * math.cos(a1),
            c.y + r * math.sin(a1), c.x, c.y, a0, sweep, r)  # fmt: skip


def _reversed(pc: Piece) -> Piece:
    x0, y0, x1, y1, cx, cy, a0, sweep, r = pc
    return (x1, y1, x0, y0, cx, cy, a0 + sweep, -sweep, r)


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


def _discretise(contours: list[list[Piece]], size: float) -> list[np.ndarray]:
    flat = [pc for c in contours for pc in c]
    lengths = np.array([abs(pc[7]) * pc[8] if pc[8] else math.hypot(pc[2] - pc[0], pc[3] - pc[1])
                        for pc in flat])  # fmt: skip
    low = np.array([max(1, math.ceil(abs(pc[7]) / (math.pi / 4) - 1e-9)) if pc[8] else 1
                    for pc in flat])  # fmt: skip
    counts = segment_counts(lengths, size, low)
    rings, at = [], 0
    for c in contours:
        pts = []
        for pc in c:
            n = int(counts[at])
            at += 1
            t = np.arange(n) / n
            if pc[8]:
                a = pc[6] + t * pc[7]
                pts.append(np.c_[pc[4] + pc[8] * np.cos(a), pc[5] + pc[8] * np.sin(a)])
            else:
                pts.append(np.c_[pc[0] + t * (pc[2] - pc[0]), pc[1] + t * (pc[3] - pc[1])])
        rings.append(np.concatenate(pts))
    return rings

