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
entities are ignored (refused when they are all there is).

Hostile drawings: a file of more than :data:`MAX_DXF_BYTES` is not read, a modelspace of more
than :data:`MAX_DXF_ENTITIES` entities is refused before any piece is built, splines of more
than :data:`MAX_SPLINE_POINTS` points before any is flattened, and every entity is
checked as its piece is built — finite coordinates and bulges, a positive finite radius, a bulge
short of a full turn, a spline ezdxf can follow — any failure (ezdxf's own exceptions included)
naming the entity by type and handle (``LWPOLYLINE #2A vertex 3 has a non-finite bulge``). The
mesh is then estimated from the contours' exact lengths, area and curvature
(:func:`freemesh.geom.discretise.check_estimate`) before any piece is cut into segments. ezdxf's
log is silenced while it reads: its notes are about the file's structure, and a refused input
prints nothing but its error. Failures are one-line :class:`~freemesh.errors.DomainError`.
"""

from __future__ import annotations

import contextlib
import logging
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from freemesh.errors import DomainError, one_line, printable
from freemesh.geom import planar
from freemesh.geom.discretise import (
    Sizing,
    as_sizing,
    check_estimate,
    curve_counts,
    made_even,
)
from freemesh.geom.domain import MAX_COORDINATE, Domain, parse_domain

#: (x0, y0, x1, y1, cx, cy, start angle, sweep, radius, path): radius 0 for a segment or a
#: spline, whose ``path`` is its flattened points (an ``(m, 2)`` array; None otherwise).
Piece = tuple[float, float, float, float, float, float, float, float, float, np.ndarray | None]

#: A spline is flattened to within this fraction of the drawing's extent before it is
#: discretised along its length (the nodes then lie within that of the exact curve).
SPLINE_TOLERANCE = 1e-5

#: Largest DXF file read: ezdxf takes about 90 us and 1.7 kB of memory per entity (a LINE is
#: about 120 bytes of file), so reading one this large takes about 25 s.
MAX_DXF_BYTES = 32 * 2**20

#: Most modelspace entities read (refused before any is turned into a piece): a closed chain
#: of this many LINEs is read, chained and checked in about 30 s here.
MAX_DXF_ENTITIES = 200_000

#: Most control and fit points of all SPLINEs together, checked before ezdxf flattens any:
#: a spline is flattened into about four points per control point, 10^5 a second here.
MAX_SPLINE_POINTS = 200_000

#: The entity types that make contours; any other is skipped.
_CURVES = ("LWPOLYLINE", "POLYLINE", "CIRCLE", "LINE", "ARC", "SPLINE")


class _EntityError(Exception):
    """What is wrong with one entity (the caller adds the file and the entity's name)."""


def load_dxf(path: str | Path, size: float | Sizing) -> Domain:
    """The drawing's closed contours as a :class:`Domain` at about ``size`` (module docstring)."""
    p = Path(path)
    sizing = as_sizing(size)
    contours = read_contours(p)
    flat = [pc for c in contours for pc in c]
    lengths, curvature, low = _measures(flat)
    check_estimate(f"'{printable(str(p))}'", _area(contours), lengths, sizing, curvature, low)
    rings = _discretise(contours, sizing, (lengths, curvature, low))
    areas = [abs(planar.signed_area(r)) for r in rings]
    outer = int(np.argmax(areas))
    holes = [r.tolist() for k, r in enumerate(rings) if k != outer]
    return parse_domain(
        {"name": p.stem, "outer": rings[outer].tolist(), "holes": holes}, odd_boundary="error"
    )


def read_contours(p: Path) -> list[list[Piece]]:
    """The drawing's closed contours, each a list of pieces end to end (module docstring:
    every entity checked, every failure one :class:`DomainError` line)."""
    import ezdxf

    shown = printable(str(p))
    if not p.is_file():
        raise DomainError(f"cannot read '{shown}': no such file")
    if p.stat().st_size > MAX_DXF_BYTES:
        raise DomainError(
            f"DXF file '{shown}' has {p.stat().st_size:,} bytes; at most {MAX_DXF_BYTES:,} are read"
        )
    with _quiet_ezdxf():
        try:
            doc = ezdxf.readfile(str(p))
        except Exception as exc:  # ezdxf: DXFStructureError, IOError, UnicodeDecodeError, ...
            raise DomainError(f"cannot read DXF file '{shown}': {one_line(exc)}") from None
        msp = doc.modelspace()
        if len(msp) > MAX_DXF_ENTITIES:
            raise DomainError(
                f"DXF file '{shown}' has {len(msp):,} entities; at most "
                f"{MAX_DXF_ENTITIES:,} are read"
            )
        contours, labels, loose, loose_labels, splines = [], [], [], [], []
        for e in msp:
            kind = e.dxftype()
            if kind not in _CURVES:
                continue
            label = _Label(e)
            try:
                if kind == "LWPOLYLINE" and e.closed:
                    contours.append(_polyline([(x, y, b) for x, y, *_, b in e.get_points("xyseb")]))
                    labels.append(label)
                elif kind == "POLYLINE" and e.is_closed:
                    pts = [(v.dxf.location.x, v.dxf.location.y, v.dxf.bulge) for v in e.vertices]
                    contours.append(_polyline(pts))
                    labels.append(label)
                elif kind == "CIRCLE":
                    c, r = e.dxf.center, _radius(e.dxf.radius)
                    _finite("the centre", c.x, c.y)
                    contours.append(
                        [(c.x + r, c.y, c.x + r, c.y, c.x, c.y, 0.0, 2 * math.pi, r, None)]
                    )
                    labels.append(label)
                elif kind in ("LINE", "ARC"):
                    loose.append(_line_or_arc(e))
                    loose_labels.append(label)
                elif kind == "SPLINE":
                    splines.append((e, label, _spline_path(e)))
            except _EntityError as exc:
                raise DomainError(f"DXF file '{shown}': {label} {exc}") from None
            except Exception as exc:  # ezdxf's own, on an entity it read but cannot follow
                raise DomainError(
                    f"DXF file '{shown}': {label} cannot be read: {type(exc).__name__}: "
                    f"{one_line(exc)}"
                ) from None
        if splines:
            points = sum(len(e.control_points) + len(e.fit_points) for e, _, _ in splines)
            if points > MAX_SPLINE_POINTS:
                raise DomainError(
                    f"DXF file '{shown}' has splines of {points:,} points in all; at most "
                    f"{MAX_SPLINE_POINTS:,} are read"
                )
            box = np.array([(v.x, v.y) for _, _, q in splines for v in q.control_vertices()])
            extent = float(np.ptp(box, axis=0).max()) if len(box) else 0.0
            if not extent > 0.0:
                raise DomainError(f"DXF file '{shown}': its splines have no extent")
            for e, label, q in splines:
                try:
                    pc = _spline(q, SPLINE_TOLERANCE * extent, bool(e.closed))
                except _EntityError as exc:
                    raise DomainError(f"DXF file '{shown}': {label} {exc}") from None
                except Exception as exc:  # ezdxf's flattening
                    raise DomainError(
                        f"DXF file '{shown}': {label} cannot be followed: "
                        f"{type(exc).__name__}: {one_line(exc)}"
                    ) from None
                if math.hypot(pc[2] - pc[0], pc[3] - pc[1]) <= 1e-9 * extent:
                    contours.append([pc])
                    labels.append(label)
                else:
                    loose.append(pc)
                    loose_labels.append(label)
    for chain, label in _chains(loose, loose_labels, shown):
        contours.append(chain)
        labels.append(label)
    if not contours:
        raise DomainError(
            f"DXF file '{shown}' has no closed contour (closed polylines, circles, "
            "or lines and arcs that meet)"
        )
    for contour, label in zip(contours, labels, strict=True):
        if not sum(_piece_length(pc) for pc in contour) > 0.0:
            raise DomainError(f"DXF file '{shown}': {label} makes a contour of no length")
    return contours


@contextlib.contextmanager
def _quiet_ezdxf() -> Iterator[None]:
    """ezdxf's log records dropped (not printed by logging's last-resort handler)."""
    log = logging.getLogger("ezdxf")
    handler, propagate = logging.NullHandler(), log.propagate
    log.addHandler(handler)
    log.propagate = False
    try:
        yield
    finally:
        log.removeHandler(handler)
        log.propagate = propagate


class _Label:
    """An entity's name as the user's DXF tools give it, type and handle (``LINE #2A``), made
    only when shown: a drawing may hold 10^5 entities."""

    __slots__ = ("handle", "kind")

    def __init__(self, e) -> None:
        self.kind, self.handle = e.dxftype(), e.dxf.get("handle", None)

    def __str__(self) -> str:
        return f"{self.kind} #{printable(str(self.handle))}" if self.handle else self.kind


def _finite(what: str, x: float, y: float) -> None:
    """Refuse a point that is not finite or beyond the coordinates a domain takes."""
    if not (abs(x) <= MAX_COORDINATE and abs(y) <= MAX_COORDINATE):  # False for NaN too
        why = "a non-finite" if not (math.isfinite(x) and math.isfinite(y)) else "too large a"
        bound = "" if why == "a non-finite" else f" (beyond {MAX_COORDINATE:g})"
        raise _EntityError(f"{what} has {why} coordinate{bound}: ({x:g}, {y:g})")


def _radius(r: float) -> float:
    if not (math.isfinite(r) and 0.0 < r <= MAX_COORDINATE):
        raise _EntityError(f"has radius {r:g}; it must be a positive, finite number")
    return float(r)


def _polyline(points: list[tuple[float, float, float]]) -> list[Piece]:
    """A closed polyline's pieces; every vertex and bulge checked (named by vertex index)."""
    for i, (x, y, b) in enumerate(points):
        _finite(f"vertex {i}", x, y)
        if not math.isfinite(b):
            raise _EntityError(f"vertex {i} has a non-finite bulge ({b:g})")
    pieces = []
    for i, (x0, y0, b) in enumerate(points):
        x1, y1, _ = points[(i + 1) % len(points)]
        pieces.append(_bulge_piece(x0, y0, x1, y1, b, i))
    return pieces


def _bulge_piece(x0: float, y0: float, x1: float, y1: float, bulge: float, i: int) -> Piece:
    """A segment, or the arc of ``bulge`` (tan of a quarter of its signed sweep) from vertex
    ``i``; a bulge so large that the sweep rounds to a full turn is refused (its circle would
    be without bound), and between coincident vertices a bulge has no arc: a point."""
    vx, vy = x1 - x0, y1 - y0
    chord = math.hypot(vx, vy)
    if abs(bulge) < 1e-12 or chord == 0.0:
        return (x0, y0, x1, y1, 0.0, 0.0, 0.0, 0.0, 0.0, None)
    sweep = 4.0 * math.atan(bulge)
    if abs(sweep) >= 2.0 * math.pi:
        raise _EntityError(f"vertex {i} has a bulge of {bulge:g}: an arc of a full turn")
    d = 0.5 * chord / math.tan(0.5 * sweep)
    cx, cy = 0.5 * (x0 + x1) - vy / chord * d, 0.5 * (y0 + y1) + vx / chord * d
    radius = 0.5 * chord / abs(math.sin(0.5 * sweep))
    return (x0, y0, x1, y1, cx, cy, math.atan2(y0 - cy, x0 - cx), sweep, radius, None)


def _line_or_arc(e) -> Piece:
    if e.dxftype() == "LINE":
        a, b = e.dxf.start, e.dxf.end
        _finite("the start", a.x, a.y)
        _finite("the end", b.x, b.y)
        return (a.x, a.y, b.x, b.y, 0.0, 0.0, 0.0, 0.0, 0.0, None)
    c, r = e.dxf.center, _radius(e.dxf.radius)
    _finite("the centre", c.x, c.y)
    if not (math.isfinite(e.dxf.start_angle) and math.isfinite(e.dxf.end_angle)):
        raise _EntityError("has a non-finite start or end angle")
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


def _spline_path(e):
    """A SPLINE's ezdxf path, its defining points checked first (ezdxf fails on some
    degenerate ones, e.g. coincident fit points, with an IndexError of its own)."""
    import ezdxf.path

    for what, points in (("control point", e.control_points), ("fit point", e.fit_points)):
        for i, v in enumerate(points):
            _finite(f"{what} {i}", v[0], v[1])
    try:
        return ezdxf.path.make_path(e)
    except Exception as exc:
        raise _EntityError(
            f"cannot be drawn as a curve ({type(exc).__name__}: {one_line(exc)})"
        ) from None


def _spline(path, tolerance: float, closed: bool) -> Piece:
    """A SPLINE's ezdxf path as a piece through its points flattened to within ``tolerance``
    (a spline flagged closed whose path stops short is closed by its chord)."""
    pts = np.array([(v.x, v.y) for v in path.flattening(tolerance)], dtype=np.float64)
    if len(pts) < 2 or not np.isfinite(pts).all():
        raise _EntityError("cannot be followed as a curve (too few or non-finite points)")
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


def _piece_area(pc: Piece, ox: float, oy: float) -> float:
    """The piece's term of its contour's signed area, ``1/2 (x dy - y dx)`` integrated along
    it about the origin ``(ox, oy)``: exact on arcs, the shoelace of a spline's path."""
    x0, y0, x1, y1 = pc[0] - ox, pc[1] - oy, pc[2] - ox, pc[3] - oy
    if pc[9] is not None:
        x, y = pc[9][:, 0] - ox, pc[9][:, 1] - oy
        return 0.5 * float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))
    if pc[8]:  # x = cx + r cos a, y = cy + r sin a: cx dy - cy dx + r^2 da
        cx, cy, r = pc[4] - ox, pc[5] - oy, pc[8]
        return 0.5 * (cx * (y1 - y0) - cy * (x1 - x0) + r * r * pc[7])
    return 0.5 * (x0 * y1 - x1 * y0)


def _area(contours: list[list[Piece]]) -> float:
    """The area the contours enclose before any is discretised: the largest less the others
    (they must be its holes, which parse_domain checks later), at least 0."""
    with np.errstate(all="ignore"):  # overflow to inf is refused by the caller's estimate
        areas = sorted(abs(sum(_piece_area(pc, c[0][0], c[0][1]) for pc in c)) for c in contours)
    return max(0.0, areas[-1] - sum(areas[:-1]))


def _chains(pieces: list[Piece], labels: list, shown: str) -> list[tuple[list[Piece], object]]:
    """LINEs, ARCs and open SPLINEs joined end to end into closed contours (either direction),
    each with the name of its first entity.

    From the first unused piece, the chain grows by the first unused piece, in drawing order,
    with an end within ``tol`` of the chain's open end (its start before its end), until the
    open end returns within ``tol`` of the chain's start. The candidates are found in a
    dictionary of end points quantised to square cells of side ``2 tol`` (the at most 2 x 2
    cells that the square of side ``2 tol`` round a point meets hold every end within
    ``tol``), so the cost is about linear in the pieces, not quadratic.
    """
    if not pieces:
        return []
    ends = np.array([[pc[0], pc[1], pc[2], pc[3]] for pc in pieces], dtype=np.float64)
    pts = ends.reshape(-1, 2)  # row 2k: the start of piece k, 2k + 1: its end
    tol = 1e-9 * max(float(np.ptp(pts, axis=0).max()), 1.0)
    side = 2.0 * tol
    origin = pts.min(axis=0)
    ox, oy = float(origin[0]), float(origin[1])
    px, py = pts[:, 0].tolist(), pts[:, 1].tolist()
    grid: dict[tuple[int, int], list[int]] = {}
    for idx, cell in enumerate(np.floor((pts - origin) / side).astype(np.int64).tolist()):
        grid.setdefault(tuple(cell), []).append(idx)  # ascending: drawing order, start first
    used = [False] * len(pieces)

    def nearest(x: float, y: float) -> int:
        """The smallest end index of an unused piece within ``tol`` of ``(x, y)``; -1 if none."""
        best = -1
        xs = range(math.floor((x - ox - tol) / side), math.floor((x - ox + tol) / side) + 1)
        ys = range(math.floor((y - oy - tol) / side), math.floor((y - oy + tol) / side) + 1)
        for cx in xs:
            for cy in ys:
                bucket = grid.get((cx, cy))
                if not bucket:
                    continue
                if used[bucket[0] >> 1]:  # drop what earlier chains took
                    bucket[:] = [i for i in bucket if not used[i >> 1]]
                for idx in bucket:
                    if best >= 0 and idx >= best:
                        break
                    if not used[idx >> 1] and math.hypot(px[idx] - x, py[idx] - y) <= tol:
                        best = idx
                        break
        return best

    out, first = [], 0
    while True:
        while first < len(pieces) and used[first]:
            first += 1
        if first == len(pieces):
            return out
        used[first] = True
        chain = [pieces[first]]
        while math.hypot(chain[-1][2] - chain[0][0], chain[-1][3] - chain[0][1]) > tol:
            x, y = chain[-1][2], chain[-1][3]
            idx = nearest(x, y)
            if idx < 0:
                raise DomainError(
                    f"DXF file '{shown}': lines and arcs from ({chain[0][0]:g}, "
                    f"{chain[0][1]:g}) do not close into a contour (open end at ({x:g}, {y:g}))"
                )
            k = idx >> 1
            used[k] = True
            chain.append(pieces[k] if idx % 2 == 0 else _reversed(pieces[k]))
        out.append((chain, labels[first]))


def _measures(flat: list[Piece]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every piece's length, (largest) curvature and fewest segments: an arc at least one
    segment per 45 degrees, a closed spline at least three, anything else one."""
    with np.errstate(all="ignore"):  # huge coordinates: inf, refused by the estimate
        lengths = np.array([_piece_length(pc) for pc in flat], dtype=np.float64)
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
            ],
            dtype=np.float64,
        )
    return lengths, curvature, low


def _discretise(
    contours: list[list[Piece]],
    size: float | Sizing,
    measures: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> list[np.ndarray]:
    """Every contour as a ring of points (module docstring); ``measures`` are
    :func:`_measures` of its pieces when the caller has them already."""
    sizing = as_sizing(size)
    flat = [pc for c in contours for pc in c]
    lengths, curvature, low = _measures(flat) if measures is None else measures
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
