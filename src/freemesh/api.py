"""The Python API (CONTRACTS.md, "Python API"): ``freemesh.mesh(geometry, size=None, *,
seed=0, cleanup=True, model=None)`` returning a :class:`Mesh` that writes, measures and draws
itself.

``geometry`` is a shapely Polygon or MultiPolygon (its polygons one region, joined where they
touch), a dict of them by region name (one conforming mesh of named regions, ``quad_region``
saying which quad is where), a path to any geometry file (:mod:`freemesh.io.geometry_files`),
or a list of rings, the outer first (each a sequence of ``(x, y)``, either orientation). Bad
input of any kind (geometry, size, policy file) raises a subclass of :class:`freemesh.InputError`
(a ``ValueError``: :class:`~freemesh.DomainError`, :class:`~freemesh.PolicyError`, ...) with
the one-line message the command line prints; a valid geometry that cannot be meshed raises
:class:`freemesh.MeshingError` (a defect). A ``.geo`` file is a Gmsh script that can run
commands: it is refused unless ``trust_script=True``, and then read in a child process with a
time and memory limit.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from freemesh.errors import DomainError
from freemesh.geom.discretise import Sizing, Snapping
from freemesh.geom.mesh import Mesh as _Mesh

if TYPE_CHECKING:  # the compiled geometry (numba) is loaded when something is meshed
    from freemesh.geom.domain import Domain
    from freemesh.geom.regions import RegionSet


@dataclass(frozen=True)
class Mesh(_Mesh):
    """A finished mesh: ``nodes`` (N, 2), ``quads`` (Q, 4) counter-clockwise, ``meta``."""

    def write(self, path: str | Path) -> None:
        """Write it in the format of the extension: .json, .msh, .vtu, .inp (atomically)."""
        from freemesh.io.mesh_files import write_mesh

        write_mesh(self, path)

    def quality(self) -> dict[str, Any]:
        """The dict of ``freemesh quality --json``."""
        from freemesh.assess.metrics import mesh_quality

        return mesh_quality(self)

    def plot(self, path: str | Path) -> None:
        """A PNG of the mesh, coloured by element quality."""
        from freemesh.assess.plot import plot_mesh

        plot_mesh(self, path)

    def to_meshio(self):
        """The mesh as a ``meshio.Mesh``."""
        from freemesh.io.mesh_files import to_meshio

        return to_meshio(self)


def mesh(
    geometry: Any,
    size: float | None = None,
    *,
    seed: int = 0,
    cleanup: bool = True,
    model: str | Path | None = None,
    size_min: float | None = None,
    size_max: float | None = None,
    feature_angle: float | None = None,
    keep_points: bool = False,
    snap: float | None = None,
    trust_script: bool = False,
) -> Mesh:
    """Mesh ``geometry`` with all quads (module docstring); ``size`` discretises its boundary at
    about that size first (needed for CAD files): a polygon's outline is resampled along its
    own path, only the points where it turns by more than ``feature_angle`` degrees (default
    30) or where regions meet kept as nodes, or every given point with ``keep_points``;
    ``size_min`` / ``size_max`` bound the segments (:class:`freemesh.geom.discretise.Sizing`).
    ``snap`` is the tolerance, relative to the extent (default 1e-6), within which regions'
    points and edges are snapped together. ``model`` names a policy file (default: the shipped
    one); ``trust_script`` lets a ``.geo`` script run (in a child process with limits)."""
    sizing = sizing_of(size, size_min, size_max, feature_angle, keep_points, snap)
    return mesh_input(
        geometry, sizing, model=model, seed=seed, cleanup=cleanup, trust_script=trust_script
    ).mesh


class Meshed(NamedTuple):
    """What :func:`mesh_input` made: the mesh, and the geometry it meshed (with its
    ``warnings``)."""

    mesh: Mesh
    geometry: Domain | RegionSet


def mesh_input(
    geometry: Any,
    sizing: float | Sizing | Snapping | None = None,
    *,
    model: str | Path | None = None,
    seed: int = 0,
    cleanup: bool = True,
    odd_boundary: str = "split",
    trust_script: bool = False,
    announce: bool = True,
    accepted: Callable[[Domain | RegionSet], None] | None = None,
) -> Meshed:
    """Read, mesh and clean up: the one path of :func:`mesh`, ``freemesh mesh`` and each input
    of a batch (:mod:`freemesh.batch`). The policy is read first (a damaged ``model`` is bad
    input before any geometry is read), then the geometry (:func:`as_domain`, ``sizing`` as
    the loaders take it, :func:`sizing_of`); ``accepted`` sees it once it is accepted (the
    command line prints its warnings there), then :func:`mesh_domain` meshes it."""
    policy = load_policy(model)
    domain = as_domain(geometry, sizing, trust_script, odd_boundary)
    if accepted is not None:
        accepted(domain)
    mesh = mesh_domain(domain, policy, seed=seed, cleanup=cleanup, announce=announce)
    return Meshed(mesh, domain)


def load_policy(model: str | Path | None = None):
    """The policy of ``model`` (a policy file, checked whole: :class:`freemesh.PolicyError` for
    any damage), or the shipped one."""
    from freemesh.extraction.policy import MLPPolicy, load_shipped_policy

    return MLPPolicy.load(model) if model is not None else load_shipped_policy()


def mesh_domain(
    domain: Domain | RegionSet,
    policy=None,
    *,
    seed: int = 0,
    cleanup: bool = True,
    announce: bool = True,
) -> Mesh:
    """The mesher (and its clean-up, unless not ``cleanup``) on a loaded domain or region set,
    with ``policy`` (default: the shipped one). ``announce``: one ``note:`` line on standard
    error first when the kernels will compile
    (:func:`freemesh.geom.kernel_cache.compile_announced`, the one place that says so)."""
    from freemesh.extraction.mesher import MesherConfig
    from freemesh.extraction.regions import mesh_geometry
    from freemesh.geom.kernel_cache import compile_announced

    policy = load_policy() if policy is None else policy
    with compile_announced() if announce else contextlib.nullcontext():
        out = mesh_geometry(domain, policy, MesherConfig(cleanup=cleanup), seed=seed)
    return Mesh(**{f.name: getattr(out, f.name) for f in fields(_Mesh)})


def sizing_of(
    size: float | None,
    size_min: float | None = None,
    size_max: float | None = None,
    feature_angle: float | None = None,
    keep_points: bool = False,
    snap: float | None = None,
) -> Sizing | Snapping | None:
    """The keywords of :func:`mesh` as what the loaders take (checked there): a
    :class:`~freemesh.geom.discretise.Sizing`, a bare
    :class:`~freemesh.geom.discretise.Snapping` for ``snap`` alone, or None."""
    extra = {"snap": snap} if snap is not None else {}
    if size is None:
        given = [k for k, v in (("size_min", size_min), ("size_max", size_max),
                                ("feature_angle", feature_angle)) if v is not None]  # fmt: skip
        given += ["keep_points"] if keep_points else []
        if given:
            raise DomainError(f"{' and '.join(given)} need a size")
        return Snapping(**extra) if extra else None
    if feature_angle is not None:
        extra["feature_angle"] = feature_angle
    return Sizing(size, size_min, size_max, keep_points=keep_points, **extra)


def as_domain(
    geometry: Any,
    size: float | Sizing | Snapping | None = None,
    trust_script: bool = False,
    odd_boundary: str = "split",
) -> Domain | RegionSet:
    """The :class:`Domain` (or :class:`RegionSet`, for several polygons) of any geometry the
    API takes; ``odd_boundary`` as :func:`freemesh.io.geometry_files.load_geometry` has it
    (for files)."""
    from freemesh.io.geometry_files import (
        checked_sizing,
        checked_snap,
        load_geometry,
        polygon_domain,
        shapely_geometry,
    )

    if isinstance(geometry, str | Path):
        return load_geometry(geometry, size, odd_boundary, trust_script=trust_script)
    snap = checked_snap(size)
    h = checked_sizing(size)
    if isinstance(geometry, dict) and geometry:
        regions = [(str(k), _shapely_polygons(g)) for k, g in geometry.items()]
        return shapely_geometry(regions, "regions", h, "split", snap)
    kind = type(geometry).__name__
    if kind in ("Polygon", "MultiPolygon"):
        polygons = [("polygon", _shapely_polygons(geometry))]
        return shapely_geometry(polygons, "polygon", h, "split", snap)
    if isinstance(geometry, list | tuple) and geometry:
        try:
            rings = [[[float(x), float(y)] for x, y in ring] for ring in geometry]
        except (TypeError, ValueError, OverflowError):
            raise DomainError("geometry must be a list of rings of (x, y) points") from None
        return polygon_domain({"name": "rings", "outer": rings[0], "holes": rings[1:]}, "rings", h)
    raise DomainError(
        "geometry must be a shapely Polygon or MultiPolygon, a dict of them by region name, a "
        f"file path or a list of rings, not {kind}"
    )


def _shapely_polygons(g: Any) -> list:
    from freemesh.io.geometry_files import shapely_polygons

    polygons = shapely_polygons(g)
    if polygons is None:
        raise DomainError(
            f"a region must be a shapely Polygon or MultiPolygon, not {type(g).__name__}"
        )
    return polygons
