"""Writes the example geometries of this folder (run from anywhere; they are committed):

* ``plate.step``: a 100 x 60 plate with rounded corners (radius 8) and two round holes, a
  STEP part written by Gmsh's OCC kernel;
* ``bracket.dxf``: an 80 x 50 DXF outline whose right side is a bulge arc, with a round hole
  (a CIRCLE), written by ezdxf;
* ``materials.geojson``: two regions that share an edge, a steel plate and a rubber pad, each
  a GeoJSON feature named by ``properties.name``;
* ``lplate.json``: an L-shaped plate with a square hole, given by its corners only (the
  native domain format), the domain of ``freemesh check``'s size suggestion.

    python examples/make_examples.py
"""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent


def write_plate(path: Path) -> Path:
    import gmsh

    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        occ = gmsh.model.occ
        plate = occ.addRectangle(0, 0, 0, 100, 60, roundedRadius=8)
        holes = [(2, occ.addDisk(30, 30, 0, 10, 10)), (2, occ.addDisk(72, 30, 0, 7, 7))]
        occ.cut([(2, plate)], holes)
        occ.synchronize()
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    return path


def write_bracket(path: Path) -> Path:
    import ezdxf

    doc = ezdxf.new()
    # (x, y, start width, end width, bulge): the segment from (80, 0) bulges into an arc.
    corners = [(0, 0, 0, 0, 0), (80, 0, 0, 0, 0.5), (80, 50, 0, 0, 0), (0, 50, 0, 0, 0)]
    doc.modelspace().add_lwpolyline(corners, format="xyseb", close=True)
    doc.modelspace().add_circle((30, 25), 8)
    doc.saveas(path)
    return path


def write_materials(path: Path) -> Path:
    def feature(name: str, ring: list[list[float]]) -> dict:
        return {
            "type": "Feature",
            "properties": {"name": name},
            "geometry": {"type": "Polygon", "coordinates": [[*ring, ring[0]]]},
        }

    steel = [[0, 0], [12, 0], [12, 4], [7, 4], [7, 6], [0, 6]]
    rubber = [[7, 4], [12, 4], [12, 7], [7, 7], [7, 6]]
    features = [feature("steel", steel), feature("rubber", rubber)]
    data = {"type": "FeatureCollection", "features": features}
    path.write_text(json.dumps(data, indent=1) + "\n")
    return path


def write_lplate(path: Path) -> Path:
    data = {
        "name": "lplate",
        "outer": [[0, 0], [40, 0], [40, 15], [15, 15], [15, 30], [0, 30]],
        "holes": [[[5, 5], [10, 5], [10, 10], [5, 10]]],
    }
    path.write_text(json.dumps(data) + "\n")
    return path


def main() -> None:
    for write, name in (
        (write_plate, "plate.step"),
        (write_bracket, "bracket.dxf"),
        (write_materials, "materials.geojson"),
        (write_lplate, "lplate.json"),
    ):
        print(write(HERE / name))


if __name__ == "__main__":
    main()
