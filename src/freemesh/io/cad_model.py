"""The Gmsh side of reading a CAD part (:mod:`freemesh.io.cad`): what Gmsh knows of the part's
faces and curves, and the curves' 1D mesh at given segment counts, as plain data (lists and
floats), so that the decisions in between (the element estimate, the counts) stay with the
caller in the parent process.

It imports only numpy and gmsh (nothing of the package), and runs as a child process, the file
run as a script: ``python -c "import runpy; runpy.run_path(FILE, run_name='__main__')" MODE PATH
FD SECONDS BYTES FACES CURVES``: MODE
``import`` reads a STEP, IGES or BREP file through OCC (whose STEP translator alone takes 10 s
for one loop of 2,000 edges, and grows with its square), MODE ``script`` opens a trusted
``.geo`` script (which runs commands, loops and sleeps, writes files, may call ``Exit;``). The
child first limits itself (address space, CPU time, file size; no core file), then reads the
part in its current directory (a fresh temporary folder the parent made), and talks to the
parent in JSON lines: on file descriptor ``FD`` it sends ``{"info": ...}`` (:func:`describe`),
reads ``{"counts": [...]}`` on its standard input (anything else: it stops), sends ``{"rings":
...}`` (:func:`mesh_rings`), and exits; a failure is sent as ``{"problem": text}`` (the part
cannot be meshed), ``{"memory": text}`` or ``{"error": text}``. Its standard output and error
(whatever Gmsh, OCC and the script print, past Python's ``sys.stdout``) go to a file the parent
gave and reads for the last error line. Anything else (a timeout, a signal, ``Exit;``, no
answer) the parent tells from the way the child ended.
"""

from __future__ import annotations

import json
import os
import sys
from typing import Any

import numpy as np

#: Most faces a part may have (counted right after an import without CAD labels, before the
#: import with them and before fragmenting): the import of labels grows with the square of the
#: faces (400 faces: 3 s, 900: 16 s on an idle machine here), and a part of this many is read
#: and checked in about 3 s (10 s with the machine's two cores busy).
MAX_CAD_FACES = 300

#: Most curves the faces may have in all (after fragmenting): each costs a few Gmsh queries
#: (length, curvature, ends: about 0.1 ms) before the estimate, and one Python chain of its
#: nodes after it.
MAX_CAD_CURVES = 20_000


class CadProblem(Exception):
    """A part that cannot be meshed; the message (one line) follows the part's name."""


def import_shapes(gmsh, path: str, max_faces: int = MAX_CAD_FACES) -> None:
    """Import a STEP, IGES or BREP file into Gmsh's OCC model. The faces are counted on a
    first import without CAD labels (a second a thousand faces), and a part of more than
    ``max_faces`` is refused before the import with labels, whose time grows with their
    square."""
    occ = gmsh.model.occ
    gmsh.option.setNumber("Geometry.OCCImportLabels", 0)
    occ.importShapes(path)
    occ.synchronize()
    _check_faces(len(gmsh.model.getEntities(2)), max_faces)
    gmsh.clear()
    gmsh.option.setNumber("Geometry.OCCImportLabels", 1)
    occ.importShapes(path)
    occ.synchronize()


def _check_faces(n: int, max_faces: int) -> None:
    if n > max_faces:
        raise CadProblem(f"has {n:,} faces; at most {max_faces:,} are read")


def describe(
    gmsh,
    from_occ: bool,
    max_faces: int = MAX_CAD_FACES,
    max_curves: int = MAX_CAD_CURVES,
) -> dict[str, Any]:
    """The model's faces as data: ``names`` (one per face), ``bounds`` (each face's curve
    tags), ``curves`` (every curve once, sorted), ``owners`` (per curve, the indices of the
    faces it bounds), ``lengths``, ``closed``, ``curvature`` (per curve, the largest of 33
    samples) and ``area`` (of all faces).

    ``from_occ``: the model came from an OCC import, so touching faces are fragmented to share
    their curves (overlapping faces are refused) and lengths and areas are OCC's exact masses;
    otherwise (a script, possibly of Gmsh's own kernel) lengths are those of 257-point
    samples and areas those of the sampled boundary loops. Faces must be planar.
    """
    faces = gmsh.model.getEntities(2)
    if not faces:
        raise CadProblem("has no face to mesh")
    _check_faces(len(faces), max_faces)
    for _, tag in faces:
        kind = gmsh.model.getType(2, tag)
        if kind not in ("Plane", "Plane surface"):
            raise CadProblem(f"face {tag} is not planar (a {kind} surface)")
    names = _face_names(gmsh, faces)
    if len(faces) > 1 and from_occ:
        faces = _fragmented(gmsh, faces)
    bounds = [
        sorted({abs(c) for _, c in gmsh.model.getBoundary([f], oriented=False)}) for f in faces
    ]
    curves = sorted({c for b in bounds for c in b})
    if len(curves) > max_curves:
        raise CadProblem(f"has {len(curves):,} curves; at most {max_curves:,} are read")
    index = {c: k for k, c in enumerate(curves)}
    owners: list[list[int]] = [[] for _ in curves]
    for k, b in enumerate(bounds):
        for c in b:
            owners[index[c]].append(k)
    occ = gmsh.model.occ
    if from_occ:
        lengths = [float(occ.getMass(1, c)) for c in curves]
        area = float(sum(occ.getMass(2, t) for _, t in faces))
    else:
        lengths = [_curve_length(gmsh, c) for c in curves]
        area = float(sum(_sampled_area(gmsh, t) for _, t in faces))
    return {
        "names": names,
        "bounds": bounds,
        "curves": curves,
        "owners": owners,
        "lengths": lengths,
        "closed": [_is_closed(gmsh, c) for c in curves],
        "curvature": [_largest_curvature(gmsh, c) for c in curves],
        "area": area,
    }


def mesh_rings(
    gmsh, bounds: list[list[int]], curves: list[int], counts: list[int]
) -> list[list[list[list[float]]]]:
    """Every face's boundary rings (lists of ``[x, y, z]`` nodes, in 3D) once every curve is
    made transfinite with its count of segments and meshed in 1D (a shared curve has one set of
    nodes, so neighbouring faces get the same floats)."""
    for c, n in zip(curves, counts, strict=True):
        gmsh.model.mesh.setTransfiniteCurve(int(c), int(n) + 1)
    gmsh.model.mesh.generate(1)
    return [[ring.tolist() for ring in _chain(gmsh, b)] for b in bounds]


def _face_names(gmsh, faces: list[tuple[int, int]]) -> list[str]:
    """A face's CAD label (the last part of Gmsh's entity name), unless it is missing, repeated
    or the STEP translator's own (``Open CASCADE STEP translator ...``): then ``face<k>``."""
    labels = [gmsh.model.getEntityName(2, t).split("/")[-1].strip() for _, t in faces]
    counts: dict[str, int] = {}
    for label in labels:
        counts[label] = counts.get(label, 0) + 1
    return [
        label
        if label and not label.startswith("Open CASCADE") and counts[label] == 1
        else f"face{k + 1}"
        for k, label in enumerate(labels)
    ]


def _fragmented(gmsh, faces: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The faces made to share the curves where they touch (OCC's boolean fragment); faces
    that overlap are refused."""
    occ = gmsh.model.occ
    before = sum(occ.getMass(2, t) for _, t in faces)
    _, pieces = occ.fragment(faces[:1], faces[1:])
    occ.synchronize()
    if any(len(piece) != 1 for piece in pieces):
        raise CadProblem("has faces that overlap; regions must only touch")
    out = [piece[0] for piece in pieces]  # in the order of ``faces``
    if abs(sum(occ.getMass(2, t) for _, t in out) - before) > 1e-9 * before:
        raise CadProblem("has faces that overlap; regions must only touch")
    return out


def _largest_curvature(gmsh, c: int) -> float:
    """The largest curvature along curve ``c`` (sampled at 33 parameters; 0 on a line)."""
    lo, hi = gmsh.model.getParametrizationBounds(1, c)
    k = gmsh.model.getCurvature(1, c, np.linspace(lo[0], hi[0], 33))
    return float(np.max(np.abs(k))) if len(k) else 0.0


def _samples(gmsh, c: int, n: int) -> np.ndarray:
    """``n`` points along curve ``c`` at equal parameter steps, ends included."""
    lo, hi = gmsh.model.getParametrizationBounds(1, c)
    t = np.linspace(lo[0], hi[0], n)
    return np.asarray(gmsh.model.getValue(1, c, t), dtype=np.float64).reshape(-1, 3)


def _curve_length(gmsh, c: int) -> float:
    return float(np.linalg.norm(np.diff(_samples(gmsh, c, 257), axis=0), axis=1).sum())


def _sampled_area(gmsh, face: int) -> float:
    """A face's area from its boundary sampled at 65 points a curve: each loop's vector area
    (half the summed cross products, so the plane need not be z = const), the largest less
    the others (its holes). Curves are grouped into loops by their shared end points, as a
    script's loops may run either way round."""
    parent: dict[int, int] = {}

    def root(v: int) -> int:
        while parent.setdefault(v, v) != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    terms = []
    for _, c in gmsh.model.getBoundary([(2, face)], oriented=True):
        ends = [t for _, t in gmsh.model.getBoundary([(1, abs(c))], oriented=False)]
        key = -abs(c) if not ends else ends[0]  # a closed curve without points: a loop alone
        for t in ends[1:]:
            parent[root(t)] = root(key)
        xyz = _samples(gmsh, abs(c), 65)
        terms.append((key, xyz if c > 0 else xyz[::-1]))
    loops: dict[int, np.ndarray] = {}
    with np.errstate(all="ignore"):  # huge coordinates: inf, which the estimate refuses
        for key, xyz in terms:
            q = xyz - terms[0][1][0]
            loops[root(key)] = loops.get(root(key), 0.0) + np.cross(q[:-1], q[1:]).sum(axis=0)
        areas = sorted(0.5 * float(np.linalg.norm(v)) for v in loops.values())
    return max(0.0, areas[-1] - sum(areas[:-1])) if areas else 0.0


def _is_closed(gmsh, c: int) -> bool:
    ends = gmsh.model.getBoundary([(1, c)], oriented=False)
    return len({t for _, t in ends}) < 2


def _chain(gmsh, curves: list[int]) -> list[np.ndarray]:
    """The curves' line elements chained into closed rings of node coordinates (3D)."""
    neighbours: dict[int, list[int]] = {}
    xyz: dict[int, np.ndarray] = {}
    for c in curves:
        tags, coords, _ = gmsh.model.mesh.getNodes(1, c, includeBoundary=True)
        for t, x in zip(tags, np.asarray(coords).reshape(-1, 3), strict=True):
            xyz[int(t)] = x
        _, _, elems = gmsh.model.mesh.getElements(1, c)
        for a, b in np.asarray(elems[0], dtype=np.int64).reshape(-1, 2):
            neighbours.setdefault(int(a), []).append(int(b))
            neighbours.setdefault(int(b), []).append(int(a))
    if any(len(v) != 2 for v in neighbours.values()):
        raise CadProblem("has a face whose boundary curves do not form closed loops")
    rings, seen = [], set()
    for start in neighbours:
        if start in seen:
            continue
        ring, prev, at = [start], None, start
        seen.add(start)
        while True:
            a, b = neighbours[at]
            nxt = b if a == prev else a
            if nxt == start:
                break
            ring.append(nxt)
            seen.add(nxt)
            prev, at = at, nxt
        rings.append(np.array([xyz[t] for t in ring]))
    return rings


# ---------------------------------------------------------------------------------------------
# The child process


def _limit_self(seconds: float, memory: int) -> None:
    """This process's own limits, inherited by anything a script starts: address space, CPU
    time (a backstop to the parent's wall clock), file size (a script's ``Save``/``Printf``
    cannot fill the disk; the write fails instead of killing the process), no core file."""
    import resource
    import signal

    for what, value in (
        (resource.RLIMIT_AS, memory),
        (resource.RLIMIT_CPU, int(seconds) + 2),
        (resource.RLIMIT_FSIZE, 64 * 2**20),
        (resource.RLIMIT_CORE, 0),
    ):
        soft, hard = resource.getrlimit(what)
        value = value if hard == resource.RLIM_INFINITY else min(value, hard)
        try:
            resource.setrlimit(what, (value, hard))
        except (ValueError, OSError):  # macOS refuses RLIMIT_AS: the wall clock still holds
            pass
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


def _serve(argv: list[str]) -> int:
    """The child's work (module docstring); ``argv``: mode, path, answer fd, time limit (s),
    memory limit (bytes), most faces, most curves."""
    mode, path, fd, seconds, memory, max_faces, max_curves = argv
    os.set_inheritable(int(fd), False)  # a SystemCall's shell must not write answers
    answer = os.fdopen(int(fd), "w", encoding="utf-8")

    def send(message: dict) -> None:
        answer.write(json.dumps(message) + "\n")
        answer.flush()

    _limit_self(float(seconds), int(memory))
    try:
        import gmsh

        gmsh.initialize(readConfigFiles=False, interruptible=False)
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        if mode == "script":
            gmsh.open(path)
        else:
            import_shapes(gmsh, path, int(max_faces))
        info = describe(gmsh, mode != "script", int(max_faces), int(max_curves))
        send({"info": info})
        request = json.loads(sys.stdin.readline() or "null")
        if not isinstance(request, dict):  # the parent refused the part: nothing to mesh
            return 0
        send({"rings": mesh_rings(gmsh, info["bounds"], info["curves"], request["counts"])})
    except CadProblem as exc:
        send({"problem": str(exc)})
    except MemoryError:
        send({"memory": "out of memory"})
    except Exception as exc:  # Gmsh raises plain Exception with its last error
        if _near_limit(int(memory)):  # Gmsh's std::bad_alloc arrives as an empty Exception
            send({"memory": "out of memory"})
        else:
            send({"error": str(exc) if type(exc) is Exception else f"{type(exc).__name__}: {exc}"})
    return 0


def _near_limit(memory: int) -> bool:
    """Whether this process's peak address space (Linux's ``VmPeak``) came within a tenth of
    ``memory``."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmPeak:"):
                    return int(line.split()[1]) * 1024 > 0.9 * memory
    except (OSError, ValueError):
        pass
    return False


if __name__ == "__main__":
    code = _serve(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # no Gmsh teardown: the parent has its answer
