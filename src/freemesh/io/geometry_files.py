"""Any geometry input as a :class:`~freemesh.geom.domain.Domain`, told apart by extension
(CONTRACTS.md, "Geometry files"), optionally discretised at a target size.

- ``.json``: the two domain forms (:mod:`freemesh.io.domain_files`);
- ``.geojson``: a Polygon, MultiPolygon, Feature or FeatureCollection; ``.wkt``: a POLYGON or
  MULTIPOLYGON (read by shapely). One polygon only so far: several (regions of one mesh) are
  refused with a clear message;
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

from freemesh.errors import DomainError, one_line
from freemesh.geom.discretise import MAX_ELEMENTS, discretise_polygon, expected_elements
from freemesh.geom.domain import Domain, OddBoundary, parse_domain
from freemesh.io.cad import CAD_EXTENSIONS, load_cad
from freemesh.io.domain_files import load_domain
from freemesh.io.dxf import load_dxf

#: Extensions read as polygons by shapely.
SHAPELY_EXTENSIONS = (".geojson", ".wkt")


def load_geometry(
    path: str | Path, size: float | None = None, odd_boundary: OddBoundary = "split"
) -> Domain:
    """Read a geometry file (module docstring) as a validated domain."""
    p = Path(path)
    ext = p.suffix.lower()
    if size is not None:
        check_size(size)
    if ext in CAD_EXTENSIONS or ext == ".dxf":
        if size is None:
            raise DomainError(f"'{p}' is a CAD file: give the element size with --size")
        domain = load_dxf(p, size) if ext == ".dxf" else load_cad(p, size)
    elif ext in SHAPELY_EXTENSIONS:
        domain = parse_domain(_shapely_rings(p), default_name=p.stem, odd_boundary=odd_boundary)
    else:
        domain = load_domain(p, odd_boundary=odd_boundary)
    if size is None or ext in CAD_EXTENSIONS or ext == ".dxf":
        return check_count(domain, size)
    return at_size(check_count(domain, size), size)


def at_size(domain: Domain, size: float) -> Domain:
    """``domain`` with its rings discretised at about ``size`` (corners: the given points)."""
    rings = discretise_polygon(list(domain.rings), size)
    return parse_domain(
        {"name": domain.name, "outer": rings[0].tolist(), "holes": [r.tolist() for r in rings[1:]]},
        odd_boundary="error",
    )


def check_size(size: Any) -> None:
    """Refuse a size that is not a positive finite number."""
    if isinstance(size, bool) or not isinstance(size, int | float) or not math.isfinite(size):
        raise DomainError(f"--size must be a positive number, not {size!r}")
    if size <= 0:
        raise DomainError(f"--size must be a positive number, not {size!r}")


def check_count(domain: Domain, size: float | None) -> Domain:
    if size is not None and expected_elements(domain.area, size) > MAX_ELEMENTS:
        raise DomainError(
            f"--size {size:g} asks for about {expected_elements(domain.area, size):.3g} "
            f"elements on domain '{domain.name}' (area {domain.area:g}); more than "
            f"{MAX_ELEMENTS:,} is refused"
        )
    return domain


def _shapely_rings(p: Path) -> dict:
    """The one polygon of a GeoJSON or WKT file as the native domain object."""
    import shapely
    from shapely.geometry import MultiPolygon, Polygon, shape

    try:
        text = p.read_text()
    except OSError as exc:
        raise DomainError(f"cannot read '{p}': {one_line(exc)}") from None
    name = p.stem
    try:
        if p.suffix.lower() == ".wkt":
            geoms = [shapely.from_wkt(text.strip())]
        else:
            data = json.loads(text)
            features = _features(data, p)
            geoms, names = [], []
            for f in features:
                geoms.append(shape(f["geometry"]) if "geometry" in f else shape(f))
                names.append((f.get("properties") or {}).get("name") if "geometry" in f else None)
            name = names[0] if len(names) == 1 and isinstance(names[0], str) else name
    except DomainError:
        raise
    except Exception as exc:  # json, shapely: malformed geometry
        raise DomainError(f"cannot read '{p}': {one_line(exc)}") from None
    polygons = []
    for g in geoms:
        if isinstance(g, MultiPolygon):
            polygons += list(g.geoms)
        elif isinstance(g, Polygon):
            polygons.append(g)
        else:
            raise DomainError(f"'{p}' holds a {g.geom_type}, not a polygon")
    if not polygons:
        raise DomainError(f"'{p}' holds no polygon")
    if len(polygons) > 1:
        raise DomainError(
            f"'{p}' holds {len(polygons)} polygons; several regions in one mesh are not "
            "supported yet"
        )
    return polygon_object(polygons[0], name)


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
