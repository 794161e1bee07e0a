"""Any geometry input as a :class:`~freemesh.geom.domain.Domain`, told apart by extension
(CONTRACTS.md, "Geometry files"), optionally discretised at a target size.

- ``.json``: the two domain forms (:mod:`freemesh.io.domain_files`);
- ``.geojson``: a Polygon, MultiPolygon, Feature or FeatureCollection, every feature a region
  named by ``properties.name``; ``.wkt``: a POLYGON or MULTIPOLYGON (read by shapely). Several
  polygons are a :class:`~freemesh.geom.regions.RegionSet`: one conforming mesh, the edges
  they share discretised once;
- ``.step``/``.stp``/``.iges``/``.igs``/``.brep``/``.geo``: a planar face through Gmsh's OCC
  kernel (:mod:`freemesh.io.cad`); ``.dxf``: closed contours (:mod:`freemesh.io.dxf`); these
  need a size.

With ``size`` every boundary curve is discretised at about that size, corners kept
(:func:`freemesh.geom.discretise.discretise_polygon`); without it a polygon keeps its points as
nodes. ``size`` is refused when not a positive number or when it implies more than
:data:`~freemesh.geom.discretise.MAX_ELEMENTS` elements. Every failure is a one-line
:class:`~freemesh.errors.DomainError`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from freemesh.errors import DomainError, one_line
from freemesh.geom.discretise import (
    MAX_ELEMENTS,
    Sizing,
    discretise_polygon,
    expected_elements,
)
from freemesh.geom.domain import Domain, OddBoundary, parse_domain
from freemesh.geom.regions import RegionSet, conforming_regions
from freemesh.io.cad import CAD_EXTENSIONS, load_cad
from freemesh.io.dxf import load_dxf
from freemesh.io.files import read_json

#: Extensions read as polygons by shapely.
SHAPELY_EXTENSIONS = (".geojson", ".wkt")


def load_geometry(
    path: str | Path, size: float | Sizing | None = None, odd_boundary: OddBoundary = "split"
) -> Domain | RegionSet:
    """Read a geometry file (module docstring) as a validated domain, or as a region set when
    it holds several polygons or regions. ``size`` may carry bounds for curved boundaries
    (:class:`~freemesh.geom.discretise.Sizing`: CAD and DXF curves)."""
    p = Path(path)
    ext = p.suffix.lower()
    sizing = checked_sizing(size)
    if ext in CAD_EXTENSIONS or ext == ".dxf":
        if sizing is None:
            raise DomainError(f"'{p}' is a CAD file: give the element size with --size")
        geometry = load_dxf(p, sizing) if ext == ".dxf" else load_cad(p, sizing)
        return check_count(geometry, sizing.straight)
    h = None if sizing is None else sizing.straight
    if ext in SHAPELY_EXTENSIONS:
        return shapely_geometry(_shapely_regions(p), p.stem, h, odd_boundary)
    return polygon_domain(read_json(p, "domain file", DomainError), p.stem, h, odd_boundary)


def checked_sizing(size: float | Sizing | None) -> Sizing | None:
    """``size`` as a :class:`Sizing`, every number in it checked (:func:`check_size`)."""
    if size is None:
        return None
    if not isinstance(size, Sizing):
        check_size(size)
        return Sizing(float(size))
    check_size(size.size)
    for flag, value in (("--size-min", size.size_min), ("--size-max", size.size_max)):
        if value is not None:
            check_size(value, flag)
    return size


def polygon_domain(
    data: Any, name: str, size: float | None, odd_boundary: OddBoundary = "split"
) -> Domain:
    """A polygon (either JSON form, decoded) as a domain: its points the nodes, or, with a
    size, its corners, every edge then discretised at about that size (so three corners do,
    and an odd count of corners is no matter)."""
    if size is None:
        return check_count(parse_domain(data, default_name=name, odd_boundary=odd_boundary), None)
    corners = parse_domain(data, default_name=name, odd_boundary="keep", min_points=3)
    return at_size(check_count(corners, size), size)


def at_size(domain: Domain, size: float) -> Domain:
    """``domain`` with its rings discretised at about ``size`` (corners: the given points)."""
    rings = discretise_polygon(list(domain.rings), size)
    return parse_domain(
        {"name": domain.name, "outer": rings[0].tolist(), "holes": [r.tolist() for r in rings[1:]]},
        odd_boundary="error",
    )


def check_size(size: Any, flag: str = "--size") -> None:
    """Refuse a size that is not a positive finite number."""
    if isinstance(size, bool) or not isinstance(size, int | float) or not math.isfinite(size):
        raise DomainError(f"{flag} must be a positive number, not {size!r}")
    if size <= 0:
        raise DomainError(f"{flag} must be a positive number, not {size!r}")


def check_count(domain: Domain | RegionSet, size: float | None) -> Domain | RegionSet:
    if size is not None and expected_elements(domain.area, size) > MAX_ELEMENTS:
        raise DomainError(
            f"--size {size:g} asks for about {expected_elements(domain.area, size):.3g} "
            f"elements on domain '{domain.name}' (area {domain.area:g}); more than "
            f"{MAX_ELEMENTS:,} is refused"
        )
    return domain


def _shapely_regions(p: Path) -> list[tuple[str, list]]:
    """The regions of a GeoJSON or WKT file: ``(name, shapely polygons)`` pairs. Every GeoJSON
    feature is a region named by ``properties.name`` (features of one name are one region); a
    bare geometry, or WKT, is one region named after the file."""
    import shapely
    from shapely.geometry import shape

    try:
        text = p.read_text()
    except OSError as exc:
        raise DomainError(f"cannot read '{p}': {one_line(exc)}") from None
    try:
        if p.suffix.lower() == ".wkt":
            named = [(p.stem, shapely.from_wkt(text.strip()))]
        else:
            features = _features(json.loads(text), p)
            named = []
            for k, f in enumerate(features):
                if not isinstance(f, dict):
                    raise DomainError(f"'{p}': feature {k} is not a JSON object")
                if f.get("type") != "Feature":
                    named.append((p.stem, shape(f)))
                    continue
                if not f.get("geometry"):
                    raise DomainError(f"'{p}': feature {k} has no geometry")
                label = (f.get("properties") or {}).get("name")
                label = label if isinstance(label, str) and label.strip() else None
                default = p.stem if len(features) == 1 else f"region{k + 1}"
                named.append((label or default, shape(f["geometry"])))
    except DomainError:
        raise
    except Exception as exc:  # json, shapely: malformed geometry
        raise DomainError(f"cannot read '{p}': {one_line(exc)}") from None
    regions: dict[str, list] = {}
    for label, g in named:
        polygons = shapely_polygons(g)
        if polygons is None:
            raise DomainError(f"'{p}' holds a {g.geom_type}, not a polygon")
        regions.setdefault(label, []).extend(polygons)
    if not any(regions.values()):
        raise DomainError(f"'{p}' holds no polygon")
    return list(regions.items())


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
    regions: list[tuple[str, list]], name: str, size: float | None, odd_boundary: OddBoundary
) -> Domain | RegionSet:
    """One polygon as a :class:`Domain`; several (or several regions) as a :class:`RegionSet`
    sharing their touching edges."""
    if len(regions) == 1 and len(regions[0][1]) == 1:
        label = regions[0][0]
        return polygon_domain(polygon_object(regions[0][1][0], label), label, size, odd_boundary)
    rings = [(label, [_polygon_rings(g) for g in polys]) for label, polys in regions]
    out = conforming_regions(name, rings, size, odd_boundary)
    check_count(out, size)
    return out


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
        raise DomainError(f"'{p}' is not GeoJSON (no 'type')")
    if data["type"] == "FeatureCollection":
        return list(data.get("features") or [])
    return [data]
