"""Any geometry input as a :class:`~freemesh.geom.domain.Domain`, told apart by extension
(CONTRACTS.md, "Geometry files"), optionally discretised at a target size.

- ``.json``: the two domain forms (:mod:`freemesh.io.domain_files`);
- ``.geojson``: a Polygon, MultiPolygon, Feature or FeatureCollection, every feature a region
  named by ``properties.name``; ``.wkt``: a POLYGON or MULTIPOLYGON (read by shapely). Several
  polygons are a :class:`~freemesh.geom.regions.RegionSet`: one conforming mesh, the edges
  they share discretised once;
- ``.step``/``.stp``/``.iges``/``.igs``/``.brep``: planar faces through Gmsh's OCC kernel, and
  ``.geo`` (a Gmsh script, run only with ``trust_script=True``, in a child process with limits)
  (:mod:`freemesh.io.cad`); ``.dxf``: closed contours (:mod:`freemesh.io.dxf`); these need a
  size.

With ``size`` every boundary curve is discretised at about that size, corners kept: a
polygon's outline is resampled along its own path, only the points where it turns by more than
the feature angle or where regions meet kept as nodes (:mod:`freemesh.geom.resample`; with
``keep_points`` every given point, as :func:`freemesh.geom.discretise.discretise_polygon`
splits each edge). Without it a polygon keeps its points as nodes, and one whose segments
differ by more than a factor of 4 gets a warning that suggests a size
(:func:`freemesh.geom.discretise.spacing_warning`). Regions are snapped together first
(``snap``, :class:`~freemesh.geom.discretise.Snapping`). ``size`` is refused when not a
positive real number (any numeric type, numpy scalars too; not a bool), and, before any curve
is discretised, when it implies more than :data:`~freemesh.geom.discretise.MAX_ELEMENTS` elements or
:data:`~freemesh.geom.discretise.MAX_BOUNDARY_SEGMENTS` boundary segments
(:func:`freemesh.geom.discretise.check_estimate`). Every failure is a one-line
:class:`~freemesh.errors.DomainError`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from freemesh.errors import DomainError, one_line, printable
from freemesh.geom.discretise import (
    SNAP,
    Sizing,
    Snapping,
    as_sizing,
    check_estimate,
    discretise_polygon,
    spacing_warning,
)
from freemesh.geom.domain import Domain, OddBoundary, parse_domain
from freemesh.geom.regions import RegionSet, conforming_regions
from freemesh.io.cad import CAD_EXTENSIONS, load_cad, script_refusal
from freemesh.io.dxf import load_dxf
from freemesh.io.files import MAX_JSON_BYTES, decode_json, read_json

#: Extensions read as polygons by shapely.
SHAPELY_EXTENSIONS = (".geojson", ".wkt")


def load_geometry(
    path: str | Path,
    size: float | Sizing | Snapping | None = None,
    odd_boundary: OddBoundary = "split",
    *,
    trust_script: bool = False,
) -> Domain | RegionSet:
    """Read a geometry file (module docstring) as a validated domain, or as a region set when
    it holds several polygons or regions. ``size`` may carry bounds for curved boundaries
    (:class:`~freemesh.geom.discretise.Sizing`: CAD and DXF curves), the feature angle and
    ``keep_points`` for polygons and the snapping tolerance for regions (a bare
    :class:`~freemesh.geom.discretise.Snapping` carries it without a size). A ``.geo`` Gmsh
    script is refused unless ``trust_script`` (:func:`freemesh.io.cad.load_cad`)."""
    p = Path(path)
    ext = p.suffix.lower()
    snap = checked_snap(size)
    sizing = checked_sizing(size)
    if ext == ".geo" and not trust_script:  # before asking for a size it would not use
        raise DomainError(script_refusal(p))
    if ext in CAD_EXTENSIONS or ext == ".dxf":
        if sizing is None:
            raise DomainError(
                f"'{printable(str(p))}' is a CAD file: give the element size with --size"
            )
        if ext == ".dxf":
            return load_dxf(p, sizing)
        return load_cad(p, sizing, trust_script=trust_script)
    if ext in SHAPELY_EXTENSIONS:
        return shapely_geometry(_shapely_regions(p), p.stem, sizing, odd_boundary, snap)
    return polygon_domain(read_json(p, "domain file", DomainError), p.stem, sizing, odd_boundary)


def checked_sizing(size: Any) -> Sizing | None:
    """``size`` as a :class:`Sizing` of floats, every number in it checked (:func:`check_size`);
    None for no size (None, or a bare :class:`Snapping`)."""
    if size is None or (isinstance(size, Snapping) and not isinstance(size, Sizing)):
        return None
    if not isinstance(size, Sizing):
        return Sizing(check_size(size))
    out = Sizing(
        check_size(size.size),
        None if size.size_min is None else check_size(size.size_min, "--size-min"),
        None if size.size_max is None else check_size(size.size_max, "--size-max"),
        feature_angle=check_angle(size.feature_angle),
        keep_points=bool(size.keep_points),
        snap=checked_snap(size),
    )
    if out.size_min is not None and out.size_max is not None and out.size_min > out.size_max:
        raise DomainError(
            f"--size-min {out.size_min:g} is above --size-max {out.size_max:g}: no segment fits"
        )
    return out


def checked_snap(size: Any) -> float:
    """The snapping tolerance that ``size`` carries (:class:`Snapping`; the default for a plain
    number or None), refused unless a number from 0 to 0.01 (a hundredth of the extent: more
    would merge what a drawing means to keep apart)."""
    snap = size.snap if isinstance(size, Snapping) else SNAP
    value = _real(snap)
    if not (0.0 <= value <= 0.01):
        raise DomainError(f"--snap must be a number from 0 to 0.01, not {_shown(snap)}")
    return value


def check_angle(angle: Any) -> float:
    """A feature angle in degrees, refused unless a number strictly between 0 and 180."""
    value = _real(angle)
    if not (0.0 < value < 180.0):
        raise DomainError(
            f"--feature-angle must be a number of degrees between 0 and 180, not {_shown(angle)}"
        )
    return value


def _real(x: Any) -> float:
    """``x`` as a float when a real number of any type other than a bool; NaN otherwise."""
    if isinstance(x, numbers.Real) and not isinstance(x, bool):
        try:
            return float(x)
        except (OverflowError, ValueError):
            return math.nan
    return math.nan


def _shown(x: Any) -> str:
    try:
        shown = repr(x)
    except ValueError:  # an int of more digits than Python writes out
        shown = f"an {type(x).__name__} of more than 4300 digits"
    return printable(shown if len(shown) <= 40 else shown[:37] + "...")


def check_size(size: Any, flag: str = "--size") -> float:
    """``size`` as a float; refused unless a positive finite real number of any type (Python's,
    numpy's, a ``Fraction``) other than a bool."""
    value = math.nan
    # bool is an int to Python, but True is no size; numpy's bool is no numbers.Real.
    if isinstance(size, numbers.Real) and not isinstance(size, bool):
        try:
            value = float(size)
        except (OverflowError, ValueError):  # an int past float's range
            value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        try:
            shown = repr(size)
        except ValueError:  # an int of more digits than Python writes out
            shown = f"an {type(size).__name__} of more than 4300 digits"
        shown = shown if len(shown) <= 40 else shown[:37] + "..."
        raise DomainError(f"{flag} must be a positive number, not {printable(shown)}")
    return value


def polygon_domain(
    data: Any, name: str, size: float | Sizing | None, odd_boundary: OddBoundary = "split"
) -> Domain:
    """A polygon (either JSON form, decoded) as a domain: its points the nodes (with a warning
    when their spacing is very uneven), or, with a size, its outline resampled at about that
    size (so three corners do, and an odd count of points is no matter), once the estimate at
    that size is accepted."""
    if size is None:
        domain = parse_domain(data, default_name=name, odd_boundary=odd_boundary)
        w = spacing_warning(
            f"domain '{printable(domain.name)}'", domain.area, domain.segment_lengths()
        )
        return domain if w is None else replace(domain, warnings=(*domain.warnings, w))
    sizing = as_sizing(size)
    corners = parse_domain(data, default_name=name, odd_boundary="keep", min_points=3)
    check_estimate(f"domain '{corners.name}'", corners.area, corners.segment_lengths(), sizing)
    return at_size(corners, sizing)


def at_size(domain: Domain, size: float | Sizing) -> Domain:
    """``domain`` with its rings discretised at about ``size``: resampled along the outline
    (a :class:`Sizing`), or every given point kept and each edge split (a plain number, or
    ``keep_points``) (:func:`~freemesh.geom.discretise.discretise_polygon`)."""
    rings = discretise_polygon(list(domain.rings), size)
    out = parse_domain(
        {"name": domain.name, "outer": rings[0].tolist(), "holes": [r.tolist() for r in rings[1:]]},
        odd_boundary="error",
        duplicate_tolerance=0.0,  # nodes on a thin part may be closer than a given point's
    )
    # The warnings of reading the given points (duplicates dropped), not of the nodes.
    return replace(out, warnings=domain.warnings)


def _shapely_regions(p: Path) -> list[tuple[str, list]]:
    """The regions of a GeoJSON or WKT file: ``(name, shapely polygons)`` pairs. Every GeoJSON
    feature is a region named by ``properties.name`` (features of one name are one region); a
    bare geometry, or WKT, is one region named after the file."""
    shown = printable(str(p))
    try:
        if p.stat().st_size > MAX_JSON_BYTES:
            raise DomainError(
                f"'{shown}' has {p.stat().st_size:,} bytes; at most {MAX_JSON_BYTES:,} are read"
            )
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DomainError(f"cannot read '{shown}': {one_line(exc)}") from None
    with np.errstate(all="ignore"):  # shapely notes NaN coordinates: parse_domain refuses them
        named = _named_shapes(p, text)
    regions: dict[str, list] = {}
    for label, g in named:
        polygons = shapely_polygons(g)
        if polygons is None:
            raise DomainError(f"'{shown}' holds a {g.geom_type}, not a polygon")
        regions.setdefault(label, []).extend(polygons)
    if not any(regions.values()):
        raise DomainError(f"'{shown}' holds no polygon")
    return list(regions.items())


def _named_shapes(p: Path, text: str) -> list[tuple[str, Any]]:
    """The ``(label, shapely geometry)`` pairs of a GeoJSON or WKT text."""
    import shapely
    from shapely.geometry import shape

    shown = printable(str(p))
    try:
        if p.suffix.lower() == ".wkt":
            named = [(p.stem, shapely.from_wkt(text.strip()))]
        else:
            features = _features(decode_json(text, shown, DomainError), p)
            named = []
            for k, f in enumerate(features):
                if not isinstance(f, dict):
                    raise DomainError(f"'{shown}': feature {k} is not a JSON object")
                if f.get("type") != "Feature":
                    named.append((p.stem, shape(f)))
                    continue
                if not f.get("geometry"):
                    raise DomainError(f"'{shown}': feature {k} has no geometry")
                label = (f.get("properties") or {}).get("name")
                label = label if isinstance(label, str) and label.strip() else None
                default = p.stem if len(features) == 1 else f"region{k + 1}"
                named.append((label or default, shape(f["geometry"])))
    except DomainError:
        raise
    except Exception as exc:  # shapely: malformed geometry; RecursionError on deep nesting
        raise DomainError(f"cannot read '{shown}': {one_line(exc)}") from None
    return named


def shapely_polygons(g: Any) -> list | None:
    """The polygons of a shapely Polygon or MultiPolygon (none for an empty one); None for any
    other object."""
    from shapely.geometry import MultiPolygon, Polygon

    if isinstance(g, MultiPolygon):
        return list(g.geoms)
    if isinstance(g, Polygon):
        return [] if g.is_empty else [g]
    return None


def shapely_geometry(
    regions: list[tuple[str, list]],
    name: str,
    size: float | Sizing | None,
    odd_boundary: OddBoundary,
    snap: float | None = None,
) -> Domain | RegionSet:
    """One polygon as a :class:`Domain`; several (or several regions) as a :class:`RegionSet`
    sharing their touching edges, snapped together within ``snap`` (default: the size's, or
    :data:`~freemesh.geom.discretise.SNAP`), once the estimate at ``size`` is accepted."""
    if len(regions) == 1 and len(regions[0][1]) == 1:
        label = regions[0][0]
        return polygon_domain(polygon_object(regions[0][1][0], label), label, size, odd_boundary)
    rings = [(label, [_polygon_rings(g) for g in polys]) for label, polys in regions]
    if snap is None:
        snap = size.snap if isinstance(size, Snapping) else SNAP
    if size is None:
        return conforming_regions(name, rings, None, odd_boundary, snap=snap)
    sizing = as_sizing(size)
    _check_regions(name, [poly for _, polys in rings for poly in polys], sizing)
    return conforming_regions(name, rings, sizing, odd_boundary, snap=snap)


def _check_regions(name: str, polygons: list[list[np.ndarray]], sizing: Sizing) -> None:
    """The estimate of :func:`~freemesh.geom.discretise.check_estimate` for polygons before
    :func:`~freemesh.geom.regions.conforming_regions` discretises them: their areas (outer
    ring less holes) and every ring's edges (an edge two regions share counts twice, which
    errs on the safe side). Polygons with a non-finite point are left to it, as its validation
    refuses them, naming the point, before it discretises anything."""
    rings = [r for poly in polygons for r in poly]
    if not all(np.isfinite(r).all() for r in rings):
        return
    with np.errstate(all="ignore"):  # coordinates near float's range: inf, refused below
        area = sum(
            max(0.0, abs(_shoelace(poly[0])) - sum(abs(_shoelace(h)) for h in poly[1:]))
            for poly in polygons
        )
        lengths = np.concatenate(
            [np.linalg.norm(np.roll(r, -1, axis=0) - r, axis=1) for r in rings]
        )
    check_estimate(f"regions of '{name}'", float(area), lengths, sizing)


def _shoelace(ring: np.ndarray) -> float:
    """The signed area of a ring (counter-clockwise positive)."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _polygon_rings(polygon) -> list[np.ndarray]:
    return [
        np.asarray(r.coords, dtype=np.float64)[:-1, :2]
        for r in (polygon.exterior, *polygon.interiors)
    ]


def polygon_object(polygon, name: str) -> dict:
    """A shapely Polygon as the native domain object (closing points dropped)."""
    return {
        "name": name,
        "outer": [list(c[:2]) for c in polygon.exterior.coords[:-1]],
        "holes": [[list(c[:2]) for c in ring.coords[:-1]] for ring in polygon.interiors],
    }


def _features(data: Any, p: Path) -> list[dict]:
    if not isinstance(data, dict) or "type" not in data:
        raise DomainError(f"'{printable(str(p))}' is not GeoJSON (no 'type')")
    if data["type"] == "FeatureCollection":
        return list(data.get("features") or [])
    return [data]
