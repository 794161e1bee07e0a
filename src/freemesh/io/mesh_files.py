"""Reading and writing meshes; the format follows the file's extension (CONTRACTS.md).

* ``.json`` — FreeMesh's own: ``{"nodes": [[x, y], ...], "quads": [[a, b, c, d], ...],
  "triangles": [[a, b, c], ...], "meta": {...}}``, 0-based node indices, ``triangles`` always
  present (possibly empty). The only format that carries ``meta``.
* ``.msh`` — Gmsh 2.2 ASCII (meshio's ``gmsh22``; reading also accepts Gmsh 4.1).
* ``.vtu`` — VTK unstructured grid.
* ``.inp`` — Abaqus, quads as ``CPS4`` and triangles as ``CPS3``.

A mesh of several regions (``quad_region``, names in ``meta["regions"]``) writes them as the
top-level ``"quad_region"`` list in JSON, physical groups named after the regions in ``.msh``
(tags 1, 2, ... in the order of ``meta["regions"]``), a ``region`` cell array in ``.vtu`` and
one element set per region in ``.inp``. Names are escaped where the format has syntax, so any
name round-trips and none can inject a line: a ``.msh`` physical name has ``"``, ``%``, ``\\``
and control characters percent-encoded (``%22``; :func:`msh_name`, undone on reading), an
``.inp`` set name is letters and digits with every other character as ``_XX`` (its UTF-8 bytes
in hex; :func:`inp_set_name`, which two different names never share). Reading ``.json`` and
``.msh`` gives the regions back.

Nodes are 2D (y-up); the meshio formats store them in 3D with ``z = 0`` and reading drops ``z``.
Every element read back is reordered counter-clockwise (:meth:`Mesh.oriented`). Writing is
atomic: the mesh goes to a temporary file in the target's directory, which is renamed over the
target only once complete, so a failed write leaves an existing file untouched.
"""

from __future__ import annotations

import contextlib
import io
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from freemesh.errors import MeshFormatError, one_line, printable
from freemesh.geom.mesh import Mesh
from freemesh.io.files import atomic_write, read_json, regular_file, write_text

#: Extension -> meshio format name for writing (``None``: FreeMesh's own JSON).
_WRITE_FORMATS: dict[str, str | None] = {
    ".json": None,
    ".msh": "gmsh22",
    ".vtu": "vtu",
    ".inp": "abaqus",
}
#: meshio's "gmsh" reader tells 2.2 from 4.1 by the header, so Gmsh's own files read too.
_READ_FORMATS: dict[str, str | None] = {**_WRITE_FORMATS, ".msh": "gmsh"}

SUPPORTED_EXTENSIONS: tuple[str, ...] = tuple(_WRITE_FORMATS)

#: Largest mesh file read (a mesh of 10^6 quads is about 100 MB in any of the formats).
MAX_MESH_BYTES = 1024 * 2**20

#: Abaqus plane-stress element names (meshio would pick CAX4P / R3D3).
_ABAQUS_NAMES = {"quad": "CPS4", "triangle": "CPS3"}

#: meshio cell types that may accompany a 2D mesh (e.g. in a .msh file written by Gmsh) and are
#: skipped on reading; any other type besides quads and triangles is an error.
_IGNORED_CELL_TYPES = frozenset({"vertex", "line", "line3"})


def write_mesh(mesh: Mesh, path: str | Path) -> None:
    """Write ``mesh`` to ``path`` in the format given by its extension, atomically.

    Raises :class:`MeshFormatError` for an unknown extension or a mesh that the format cannot
    hold (e.g. ``meta`` that is not JSON-serialisable); ``OSError`` from the file system passes
    through. On any failure the temporary file is removed and an existing ``path`` is untouched.
    """
    p = Path(path)
    ext = _extension(p)
    fmt = _WRITE_FORMATS[ext]
    if fmt is None:
        text = _to_json_text(mesh)
        write_text(text, p)
        return
    if fmt == "abaqus":
        atomic_write(p, lambda tmp: _write_abaqus(mesh, tmp))
    else:
        atomic_write(p, lambda tmp: _write_meshio(mesh, tmp, fmt))


def read_mesh(path: str | Path) -> Mesh:
    """Read a mesh written in one of the supported formats; raises :class:`MeshFormatError`.

    The result has 2D nodes, elements counter-clockwise, and ``meta`` only for ``.json``.
    """
    p = Path(path)
    ext = _extension(p)
    regular_file(p, "mesh file", MeshFormatError, MAX_MESH_BYTES)
    fmt = _READ_FORMATS[ext]
    mesh = _read_json(p) if fmt is None else _read_meshio(p, fmt)
    return mesh.oriented()


def _extension(p: Path) -> str:
    ext = p.suffix.lower()
    if ext not in _WRITE_FORMATS:
        shown = f"'{p.suffix}'" if p.suffix else "no extension"
        raise MeshFormatError(
            f"unknown mesh format {shown} of '{p.name}' "
            f"(supported: {', '.join(SUPPORTED_EXTENSIONS)})"
        )
    return ext


# ---------------------------------------------------------------------------------------------
# JSON


def _to_json_text(mesh: Mesh) -> str:
    data = {
        "nodes": mesh.nodes.tolist(),
        "quads": mesh.quads.tolist(),
        "triangles": mesh.triangles.tolist(),
        "meta": mesh.meta,
    }
    if mesh.quad_region is not None:
        data["quad_region"] = mesh.quad_region.tolist()
    try:
        # allow_nan=False: NaN / Infinity are not JSON and other tools would refuse the file.
        return json.dumps(data, default=_json_default, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise MeshFormatError(f"mesh cannot be written as JSON: {_one_line(exc)}") from None


def _json_default(obj: Any) -> Any:
    # numpy scalars and arrays commonly end up in meta (counts, timings).
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, set | frozenset):
        return sorted(obj)
    raise TypeError(f"meta value of type {type(obj).__name__} is not JSON-serialisable")


def _read_json(p: Path) -> Mesh:
    data = read_json(p, "mesh file", MeshFormatError)
    if not isinstance(data, dict):
        raise MeshFormatError(f"'{p}' is not a mesh object (a JSON {type(data).__name__})")
    missing = [k for k in ("nodes", "quads") if k not in data]
    if missing:
        raise MeshFormatError(f"'{p}' has no '{missing[0]}'")
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise MeshFormatError(f"'{p}': 'meta' must be an object")
    nodes = _json_array(p, data["nodes"], "nodes", 2, np.float64)
    quads = _json_array(p, data["quads"], "quads", 4, np.int64)
    tris = _json_array(p, data.get("triangles", []), "triangles", 3, np.int64)
    region = data.get("quad_region")
    if region is not None:
        names = meta.get("regions")
        if (
            not isinstance(region, list)
            or len(region) != len(quads)
            or not all(_is_number(r, integral=True) for r in region)
            or not isinstance(names, list)
            or not all(0 <= r < len(names) for r in region)
        ):
            raise MeshFormatError(
                f"'{p}': 'quad_region' must be one index into meta.regions per quad"
            )
    return _checked_mesh(p, nodes, quads, tris, meta, region)


def _json_array(p: Path, raw: Any, what: str, width: int, dtype: type) -> np.ndarray:
    if not isinstance(raw, list) or any(
        not isinstance(row, list)
        or len(row) != width
        or not all(_is_number(v, integral=dtype is np.int64) for v in row)
        for row in raw
    ):
        kind = "integers" if dtype is np.int64 else "numbers"
        raise MeshFormatError(f"'{p}': '{what}' must be a list of rows of {width} {kind}")
    return np.asarray(raw, dtype=dtype).reshape(-1, width)


def _is_number(v: Any, integral: bool) -> bool:
    if isinstance(v, bool):
        return False
    if integral:
        # Beyond int64 it is no node index (and numpy could not hold it).
        return isinstance(v, int) and -(2**63) <= v < 2**63
    return isinstance(v, int | float) and (isinstance(v, float) or abs(v) < 2**1023)


# ---------------------------------------------------------------------------------------------
# meshio formats


def to_meshio(mesh: Mesh):
    """The mesh as a ``meshio.Mesh`` (z = 0; quads, then triangles)."""
    import meshio

    points = np.zeros((len(mesh.nodes), 3), dtype=np.float64)
    points[:, :2] = mesh.nodes
    cells = []
    if len(mesh.quads):
        cells.append(("quad", np.asarray(mesh.quads)))
    if len(mesh.triangles):
        cells.append(("triangle", np.asarray(mesh.triangles)))
    out = meshio.Mesh(points, cells)
    if mesh.quad_region is not None:
        # Triangles (none in a region mesh so far) go to region 0 with the first quads.
        out.cell_data["region"] = [
            np.asarray(mesh.quad_region if t == "quad" else np.zeros(len(b)), dtype=np.int32)
            for t, b in cells
        ]
    return out


def region_names(mesh: Mesh) -> list[str]:
    """The region names of a mesh of several regions (``meta["regions"]``, or ``region1``, ...
    when absent)."""
    names = list(mesh.meta.get("regions") or [])
    count = (
        int(mesh.quad_region.max()) + 1 if mesh.quad_region is not None and len(mesh.quads) else 0
    )
    return names + [f"region{k + 1}" for k in range(len(names), count)]


def _write_meshio(mesh: Mesh, tmp: Path, fmt: str) -> None:
    import meshio

    m = to_meshio(mesh)
    kwargs: dict[str, Any] = {}
    if fmt == "gmsh22":
        kwargs["binary"] = False  # the contract says Gmsh 2.2 *ASCII*
        # Gmsh 2.2 element lines carry physical and elementary tags; given none, meshio fills
        # in zeros and warns. Everything belongs to surface 1, or region k to surface k + 1.
        tags = m.cell_data.pop("region", [np.zeros(len(b.data), dtype=np.int32) for b in m.cells])
        tags = [t + 1 for t in tags]
        m.cell_data = {"gmsh:physical": tags, "gmsh:geometrical": tags}
        if mesh.quad_region is not None:
            m.field_data = {
                msh_name(n): np.array([k + 1, 2]) for k, n in enumerate(region_names(mesh))
            }
    elif fmt == "abaqus" and mesh.quad_region is not None:
        region = m.cell_data.pop("region")
        m.cell_sets = {
            inp_set_name(n): [np.flatnonzero(r == k) for r in region]
            for k, n in enumerate(region_names(mesh))
        }
    try:
        with _quiet():
            meshio.write(tmp, m, file_format=fmt, **kwargs)
    except OSError:
        raise
    except Exception as exc:
        raise MeshFormatError(f"cannot write {fmt} mesh: {_one_line(exc)}") from None


def msh_name(name: str) -> str:
    """A Gmsh physical name: ``"``, ``%``, ``\\`` and control characters (also the Unicode line
    separators) percent-encoded as their UTF-8 bytes, so the name stays one quoted token on
    one line; :func:`msh_name_decoded` undoes it."""
    return "".join(
        "".join(f"%{b:02X}" for b in c.encode("utf-8"))
        if c in '"%\\' or printable(c) != c
        else c
        for c in name
    )


def msh_name_decoded(name: str) -> str:
    """The region name of a Gmsh physical name written by :func:`msh_name`."""
    from urllib.parse import unquote

    return unquote(name, errors="replace") if "%" in name else name


#: Abaqus names are at most 80 characters.
_INP_NAME_LENGTH = 80


def inp_set_name(name: str) -> str:
    """An Abaqus set name: a name of ASCII letters and digits starting with a letter stays as
    it is; any other becomes ``X_`` and the name with every character but ASCII letters and
    digits written as ``_XX`` per UTF-8 byte (``steel 2`` -> ``X_steel_202``). A plain name
    has no ``_``, and the escapes decode one way, so two different names never share a set
    name; beyond Abaqus's 80 characters the name is cut and ends in a hash of the whole."""
    import hashlib

    if name[:1].isascii() and name[:1].isalpha() and name.isascii() and name.isalnum():
        out = name
    else:
        out = "X_" + "".join(
            c if c.isascii() and c.isalnum() else "".join(f"_{b:02X}" for b in c.encode("utf-8"))
            for c in name
        )
    if len(out) > _INP_NAME_LENGTH:
        digest = hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:16]
        out = f"X_{out[: _INP_NAME_LENGTH - 21]}_H{digest}"
    return out


def _write_abaqus(mesh: Mesh, tmp: Path) -> None:
    """Write with meshio, then rename the element types to CPS4 / CPS3.

    meshio names its cell types after the *last* matching Abaqus name in its table (CAX4P for
    quads, R3D3 for triangles), which are not plane elements; its writer emits one
    ``*ELEMENT, TYPE=...`` line per cell block in block order, so the i-th such line belongs to
    the i-th block and can be renamed without parsing the element data.
    """
    _write_meshio(mesh, tmp, "abaqus")
    block_types = [t for t, arr in (("quad", mesh.quads), ("triangle", mesh.triangles)) if len(arr)]
    lines = tmp.read_text(encoding="utf-8").splitlines(keepends=True)
    k = 0
    for i, line in enumerate(lines):
        if line.upper().startswith("*ELEMENT,"):
            if k >= len(block_types):
                raise MeshFormatError("meshio's Abaqus writer wrote more element blocks than given")
            lines[i] = f"*ELEMENT, TYPE={_ABAQUS_NAMES[block_types[k]]}\n"
            k += 1
    if k != len(block_types):
        raise MeshFormatError("meshio's Abaqus writer wrote fewer element blocks than given")
    tmp.write_text("".join(lines), encoding="utf-8")


def _read_meshio(p: Path, fmt: str) -> Mesh:
    import meshio

    # The format's own reader, not meshio.read: on a ReadError meshio.read prints a message and
    # calls sys.exit(1).
    reader = {"gmsh": meshio.gmsh.read, "vtu": meshio.vtu.read, "abaqus": meshio.abaqus.read}[fmt]
    try:
        with _quiet():
            m = reader(str(p))
    except Exception as exc:  # meshio raises anything from ReadError to IndexError on bad files
        what = _FORMAT_NAMES[fmt]
        raise MeshFormatError(f"cannot read '{p}' as {what}: {_one_line(exc)}") from None
    points = np.asarray(m.points, dtype=np.float64)
    if points.size == 0:
        raise MeshFormatError(f"'{p}' holds no nodes")
    if points.ndim != 2 or points.shape[1] < 2:
        raise MeshFormatError(f"'{p}' has no 2D or 3D node coordinates")
    quads: list[np.ndarray] = []
    tris: list[np.ndarray] = []
    for block in m.cells:
        if block.type == "quad":
            quads.append(np.asarray(block.data, dtype=np.int64).reshape(-1, 4))
        elif block.type == "triangle":
            tris.append(np.asarray(block.data, dtype=np.int64).reshape(-1, 3))
        elif block.type not in _IGNORED_CELL_TYPES:
            raise MeshFormatError(
                f"'{p}' holds {block.type} elements; only linear quads and triangles are supported"
            )
    q = np.concatenate(quads) if quads else np.zeros((0, 4), dtype=np.int64)
    t = np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    meta, region = _gmsh_regions(m, fmt)
    return _checked_mesh(p, points[:, :2].copy(), q, t, meta, region)


def _gmsh_regions(m, fmt: str) -> tuple[dict[str, Any], np.ndarray | None]:
    """Named 2D physical groups of a Gmsh file as regions: ``meta["regions"]`` and the quads'
    indices into it (nothing when the file names fewer than two groups)."""
    groups = {int(v[0]): k for k, v in (m.field_data or {}).items() if len(v) > 1 and v[1] == 2}
    if fmt != "gmsh" or len(groups) < 2 or "gmsh:physical" not in m.cell_data:
        return {}, None
    tags = [
        t for b, t in zip(m.cells, m.cell_data["gmsh:physical"], strict=True) if b.type == "quad"
    ]
    if not tags:
        return {}, None
    order = sorted(groups)
    index = {tag: k for k, tag in enumerate(order)}
    tag = np.concatenate(tags)
    if not all(int(x) in index for x in np.unique(tag)):
        return {}, None
    names = [msh_name_decoded(groups[t]) for t in order]
    return {"regions": names}, np.array([index[int(x)] for x in tag])


_FORMAT_NAMES = {"gmsh": "a Gmsh mesh", "vtu": "a VTK .vtu mesh", "abaqus": "an Abaqus mesh"}


# ---------------------------------------------------------------------------------------------


def _checked_mesh(
    p: Path,
    nodes: np.ndarray,
    quads: np.ndarray,
    tris: np.ndarray,
    meta: dict[str, Any],
    quad_region: Any = None,
) -> Mesh:
    if not np.isfinite(nodes).all():
        i = int(np.argmax(~np.isfinite(nodes).all(axis=1)))
        raise MeshFormatError(f"'{p}': node {i} has a non-finite coordinate")
    n = len(nodes)
    for what, elems in (("quad", quads), ("triangle", tris)):
        bad = (elems < 0) | (elems >= n)
        if bad.any():
            i = int(np.argmax(bad.any(axis=1)))
            raise MeshFormatError(
                f"'{p}': {what} {i} refers to node {int(elems[bad][0])}, but there are {n} nodes"
            )
    return Mesh(nodes=nodes, quads=quads, triangles=tris, meta=meta, quad_region=quad_region)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Swallow meshio's coloured console warnings (it prints them to stderr via rich).

    They are not actionable for a FreeMesh user, and the command line promises one line per
    warning or error. ``redirect_stderr`` is process-wide, so this is not thread-safe for
    *other* threads' stderr output during the few milliseconds of a read or write.
    """
    with contextlib.redirect_stderr(io.StringIO()):
        yield


def _one_line(exc: BaseException) -> str:
    # meshio often raises a bare ReadError() with no message.
    return one_line(exc, f"malformed file ({type(exc).__name__})")
