"""CAD parts (STEP, IGES, BREP, and trusted .geo scripts) read by Gmsh, their boundary
discretised by Gmsh's own 1D meshing at a target size, so every boundary node lies on the exact
curve.

The part's faces must be planar and lie in one plane (a face may have several loops: an outer
contour and holes); a plane other than ``z = const`` is meshed in its own orthonormal axes,
with a warning that names them. Several faces are regions of one mesh: OCC's boolean
fragment makes touching faces share their curves (overlapping faces are refused), and each face
is a region named by its CAD label (``face1``, ... when it has none). Each curve gets
``round(length / h)`` segments, ``h`` the size or on a curved curve the local size of its
largest curvature (:class:`freemesh.geom.discretise.Sizing`), at least three on a closed
curve, and one more on the fewest best-suited curves that make every face's total even
(:func:`freemesh.geom.regions.parity_increments`); the curves are made transfinite with those
counts and meshed in 1D, so a shared curve has one set of nodes; each face's line elements are
chained into closed rings, which :func:`freemesh.geom.domain.parse_domain` orients (outer
counter-clockwise, holes clockwise). What Gmsh is asked is in :mod:`freemesh.io.cad_model`.

Gmsh runs in a child process (:mod:`freemesh.io.cad_model` run as a script by ``python -c``), in a
fresh temporary folder,
with a wall-time limit (:data:`CAD_TIME_LIMIT`), an address-space limit
(:data:`CAD_MEMORY_LIMIT`) and a file-size limit, its standard output and error (whatever Gmsh
and OCC print, such as the STEP reader's ``**** ERR StepFile`` lines) captured in a file, never
shown: its last error line is added to the error when Gmsh fails. OCC's import alone may take
minutes (its STEP translator grows with the square of a loop's edges, the import of CAD labels
with the square of the faces), and a separate Gmsh also keeps the process-wide singleton of the
baselines free. The child sends the faces' data, and once the estimate is accepted, the rings;
a timeout, the memory limit, a signal, a non-zero status or an end without an answer is one
error line.

A ``.geo`` file is a Gmsh script, which can run shell commands (``SystemCall``), write files
(``Printf > file``, ``Save``; relative to the script's folder, as Gmsh resolves them), loop or
sleep without end and end the process (``Exit;``): it is refused unless
``trust_script=True``, and then opened by the same child, within the same limits.

Bounds before work: a STEP, IGES or BREP file larger than :data:`MAX_CAD_BYTES` is not read; a
part of more than :data:`~freemesh.io.cad_model.MAX_CAD_FACES` faces is refused right after a
quick import (before its CAD labels are read and before fragmenting), one of more than
:data:`~freemesh.io.cad_model.MAX_CAD_CURVES` curves before they are measured; the element
estimate from the faces' area and the curves' lengths and curvatures
(:func:`freemesh.geom.discretise.check_estimate`) comes before any curve is meshed.

Every failure is a one-line :class:`~freemesh.errors.DomainError`.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import select
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import IO, Any

import numpy as np

from freemesh.errors import DomainError, one_line, printable
from freemesh.geom import planar
from freemesh.geom.discretise import (
    Sizing,
    as_sizing,
    check_estimate,
    curve_counts,
    extra_segment_cost,
)
from freemesh.geom.domain import Domain, parse_domain
from freemesh.geom.regions import RegionSet, parity_increments
from freemesh.io import cad_model
from freemesh.io.cad_model import MAX_CAD_CURVES, MAX_CAD_FACES

__all__ = [
    "CAD_EXTENSIONS",
    "CAD_MEMORY_LIMIT",
    "CAD_TIME_LIMIT",
    "MAX_CAD_BYTES",
    "MAX_CAD_CURVES",
    "MAX_CAD_FACES",
    "load_cad",
    "script_refusal",
]

#: Extensions read through Gmsh (``.geo`` only when trusted).
CAD_EXTENSIONS = (".step", ".stp", ".iges", ".igs", ".brep", ".geo")

#: Largest STEP, IGES or BREP file read: OCC imports about 5 kB of STEP a millisecond when its
#: loops are short (a planar part of a few hundred faces is well under a megabyte).
MAX_CAD_BYTES = 64 * 2**20

#: Wall time Gmsh's child process may take, from its start to its last answer (Python, numpy
#: and Gmsh start in about half a second; a part of MAX_CAD_FACES faces takes about 3 s, 10 s
#: on a busy machine). Below a minute, so that a hanging script's error comes first.
CAD_TIME_LIMIT = 30.0

#: Address space Gmsh's child process may use: Python, numpy and Gmsh run in 0.4 GiB of it (a
#: part of MAX_CAD_FACES faces peaks at 0.1 GiB resident), and this leaves the parent room
#: within 2 GiB.
CAD_MEMORY_LIMIT = 3 * 2**29

#: Most bytes of answers read from the child (a ring of 500,000 nodes is about 30 MB of JSON).
_MAX_ANSWER_BYTES = 512 * 2**20


def script_refusal(p: Path) -> str:
    """Why a ``.geo`` file is not opened without the user's say-so, and how to give it."""
    return (
        f"'{printable(str(p))}' is a Gmsh script, which can run commands and write files: "
        "opened only when trusted (--trust-script; trust_script=True in Python)"
    )


def load_cad(
    path: str | Path,
    size: float | Sizing,
    *,
    trust_script: bool = False,
    time_limit: float | None = None,
    memory_limit: int | None = None,
) -> Domain | RegionSet:
    """The planar faces of a CAD file with boundary nodes about ``size`` apart (module
    docstring): a :class:`Domain` for one face, a :class:`RegionSet` for several. A ``.geo``
    script is refused unless ``trust_script``. Gmsh's child process gets ``time_limit`` seconds
    and ``memory_limit`` bytes of address space (by default :data:`CAD_TIME_LIMIT` and
    :data:`CAD_MEMORY_LIMIT`)."""
    p = Path(path)
    shown = printable(str(p))
    script = p.suffix.lower() == ".geo"
    if script and not trust_script:
        raise DomainError(script_refusal(p))
    if not p.is_file():
        raise DomainError(f"cannot read '{shown}': no such file")
    if not script and p.stat().st_size > MAX_CAD_BYTES:
        raise DomainError(
            f"CAD file '{shown}' has {p.stat().st_size:,} bytes; at most {MAX_CAD_BYTES:,} are read"
        )
    seconds = CAD_TIME_LIMIT if time_limit is None else float(time_limit)
    memory = CAD_MEMORY_LIMIT if memory_limit is None else int(memory_limit)
    names, rings3d = _child_faces(p, as_sizing(size), script, seconds, memory)
    every = np.concatenate([r for rings in rings3d for r in rings])
    bad = ~np.isfinite(every).all(axis=1)
    if bad.any():
        x, y, z = every[int(np.argmax(bad))]
        raise DomainError(
            f"{'Gmsh script' if script else 'CAD file'} '{shown}' has a boundary node with a "
            f"non-finite coordinate ({x:g}, {y:g}, {z:g})"
        )
    to_plane, note = _plane_coordinates(every, shown)
    faces = [(n, [to_plane(r) for r in rings]) for n, rings in zip(names, rings3d, strict=True)]
    domains = [_face_domain(name, rings) for name, rings in faces]
    notes = (note,) if note else ()
    if len(domains) == 1:
        return replace(domains[0], name=p.stem, warnings=domains[0].warnings + notes)
    return RegionSet(
        name=p.stem,
        names=tuple(d.name for d in domains),
        parts=tuple(domains),
        part_region=tuple(range(len(domains))),
        warnings=tuple(w for d in domains for w in d.warnings) + notes,
    )


def _counts(shown: str, info: dict[str, Any], sizing: Sizing) -> np.ndarray:
    """Segments per curve (:func:`curve_counts`, every face made even), once the estimate from
    the faces' area and the curves' lengths and curvatures is accepted."""
    lengths = np.asarray(info["lengths"], dtype=np.float64)
    curvature = np.asarray(info["curvature"], dtype=np.float64)
    minimum = np.where(np.asarray(info["closed"], dtype=bool), 3, 1)
    check_estimate(f"'{shown}'", float(info["area"]), lengths, sizing, curvature, minimum)
    counts = curve_counts(lengths, curvature, sizing, minimum)
    cost = extra_segment_cost(lengths, counts, sizing.local(curvature))
    owners = [tuple(o) for o in info["owners"]]
    return parity_increments(counts, owners, cost, len(info["bounds"]))


class _Ended(Exception):
    """The child closed its answers without the one awaited."""


class _Late(Exception):
    """The time limit passed."""


class _Answers:
    """JSON lines read from the child's answer pipe, each awaited until the deadline."""

    def __init__(self, fd: int, deadline: float) -> None:
        self.fd, self.deadline, self.buffer, self.size = fd, deadline, bytearray(), 0

    def next(self) -> dict[str, Any]:
        while b"\n" not in self.buffer:
            left = self.deadline - time.monotonic()
            if left <= 0:
                raise _Late
            ready, _, _ = select.select([self.fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(self.fd, 1 << 20)
            if not chunk:
                raise _Ended
            self.buffer += chunk
            self.size += len(chunk)
            if self.size > _MAX_ANSWER_BYTES:
                raise ValueError("too long an answer")
        line, _, rest = bytes(self.buffer).partition(b"\n")
        self.buffer = bytearray(rest)
        message = json.loads(line)
        if not isinstance(message, dict):
            raise ValueError("not an object")
        return message


class _Child:
    """Gmsh's child process for one part (module docstring), and what it printed."""

    def __init__(
        self, p: Path, script: bool, seconds: float, memory: int, work: str, printed: IO[bytes]
    ) -> None:
        # cad_model imports nothing of the package: run as a file, it is this very version.
        source = str(Path(cad_model.__file__))
        runner = f"import runpy; runpy.run_path({source!r}, run_name='__main__')"
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MALLOC_ARENA_MAX="2")
        env["PYTHONWARNINGS"] = "ignore"  # its printing is captured, never shown
        read_fd, write_fd = os.pipe()
        argv = ["script" if script else "import", str(p.resolve()), str(write_fd)]
        argv += [repr(seconds), str(memory), str(MAX_CAD_FACES), str(MAX_CAD_CURVES)]
        self.printed, self.memory = printed, memory
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-c", runner, *argv],
                cwd=work,
                env=env,
                stdin=subprocess.PIPE,
                stdout=printed,
                stderr=printed,
                pass_fds=(write_fd,),
                start_new_session=True,  # its own process group: killed with what it starts
            )
        except OSError:
            os.close(read_fd)
            raise
        finally:
            os.close(write_fd)
        self.read_fd = read_fd
        self.answers = _Answers(read_fd, time.monotonic() + seconds)

    def send(self, message: dict) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write((json.dumps(message) + "\n").encode())
        self.proc.stdin.flush()

    def output(self) -> str:
        """What the child printed (the first MiB)."""
        self.printed.seek(0)
        return self.printed.read(1 << 20).decode("utf-8", errors="replace")

    def reap(self, timeout: float):
        """Wait up to ``timeout`` for the child to end (then kill it); its resource usage."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            pid, status, usage = os.wait4(self.proc.pid, os.WNOHANG)
            if pid:
                self.proc.returncode = os.waitstatus_to_exitcode(status)
                return usage
            time.sleep(0.02)
        self.stop()
        return None

    def stop(self) -> None:
        """Kill the child's process group (a script's own children too), reap the child and
        close the pipes."""
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.proc.pid, signal.SIGKILL)  # its group id is its pid
        if self.proc.returncode is None:
            with contextlib.suppress(ChildProcessError):
                self.proc.wait()
        os.close(self.read_fd)
        if self.proc.stdin is not None:
            with contextlib.suppress(OSError):
                self.proc.stdin.close()


def _child_faces(
    p: Path, sizing: Sizing, script: bool, seconds: float, memory: int
) -> tuple[list[str], list[list[np.ndarray]]]:
    """The faces' names and 3D rings of a CAD file (or a trusted script), read by Gmsh in a
    child process (module docstring) that is killed, with anything it started, on return."""
    shown = printable(str(p))
    head = f"Gmsh script '{shown}'" if script else f"CAD file '{shown}'"
    with (
        tempfile.TemporaryDirectory(prefix="freemesh-gmsh-") as work,
        tempfile.TemporaryFile() as printed,
    ):
        try:
            child = _Child(p, script, seconds, memory, work, printed)
        except OSError as exc:
            raise DomainError(f"{head}: cannot start Gmsh's process: {one_line(exc)}") from None
        try:
            info = _answer(child, "info", head)
            child.send({"counts": _counts(shown, info, sizing).tolist()})
            rings = _answer(child, "rings", head)
            names = [str(n) for n in info["names"]]
            faces = [[np.asarray(r, dtype=np.float64).reshape(-1, 3) for r in f] for f in rings]
            if len(faces) != len(names) or not all(faces):
                raise ValueError("faces without rings")
            return names, faces
        except _Late:
            what = "a trusted script" if script else "reading a CAD file"
            raise DomainError(
                f"{head} took more than {seconds:g} s (the time limit for {what}), so it was "
                "stopped"
            ) from None
        except (_Ended, BrokenPipeError):
            usage = child.reap(5.0)
            raise DomainError(_ending(head, script, child, usage)) from None
        except DomainError:
            raise
        except (ValueError, KeyError, TypeError, IndexError):  # not what the child sends
            raise DomainError(f"{head}: Gmsh's process answered in an odd form") from None
        finally:
            child.stop()


def _answer(child: _Child, key: str, head: str) -> Any:
    """The awaited answer ``key`` from the child, or its report of a failure as an error."""
    message = child.answers.next()
    if "problem" in message:
        raise DomainError(f"{head} {printable(str(message['problem']))}")
    if "memory" in message:
        raise DomainError(_memory_note(head, child.memory))
    if "error" in message:
        text = " ".join(str(message["error"]).split())
        text = printable(text if len(text) <= 200 else text[:197] + "...") or "Gmsh failed"
        raise DomainError(f"cannot read {head}: {text}{_detail(child.output(), text)}")
    return message[key]


def _ending(head: str, script: bool, child: _Child, usage) -> str:
    """What the way the child ended says: ``Exit;`` (status 0 without an answer), the memory
    limit (its peak near it), a signal, a non-zero status; with its last error line."""
    detail = _detail(child.output())
    code = child.proc.returncode
    peak = 1024 * usage.ru_maxrss if usage is not None else 0
    if code == 0:
        why = "(Exit;?) " if script else ""
        return f"{head} ended Gmsh's process {why}before its geometry was read{detail}"
    if peak > 0.8 * child.memory:  # what it printed then is about failed allocations
        return _memory_note(head, child.memory)
    if code is not None and code < 0:
        name = signal.Signals(-code).name if -code in signal.valid_signals() else str(-code)
        return f"{head} stopped Gmsh's process by {name}{detail}"
    return f"{head} stopped Gmsh's process with exit status {code}{detail}"


def _memory_note(head: str, memory: int) -> str:
    return f"{head} needs more than Gmsh's memory limit ({memory / 2**30:.3g} GiB)"


_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def _detail(text: str, said: str = "") -> str:
    """The last error line of what Gmsh, OCC or a script printed, as `` (Gmsh: ...)``; empty
    when there is none or ``said`` has it already."""
    lines = [_ANSI.sub("", line).strip(" *\t\r") for line in text.splitlines()]
    errors = [ln for ln in lines if re.search(r"\bERR\b|error|fail", ln, re.IGNORECASE)]
    if not errors:
        return ""
    line = " ".join(errors[-1].replace("ERR ", "").split())
    if line in said:
        return ""
    line = printable(line if len(line) <= 160 else line[:157] + "...")
    return f" (Gmsh: {line})"


def _plane_coordinates(xyz: np.ndarray, shown: str):
    """The map from 3D points to 2D coordinates in the faces' plane, and a warning when it is
    not ``z = const``: then the plane's own orthonormal axes (origin and axes in the warning).
    Faces in different planes are refused."""
    with np.errstate(all="ignore"):  # huge coordinates: caught by parse_domain
        extent = float(np.ptp(xyz, axis=0).max()) if len(xyz) else 0.0
        tol = 1e-9 * max(extent, 1e-300)
        if not len(xyz) or np.ptp(xyz[:, 2]) <= tol:
            return (lambda x: x[..., :2]), None
        origin = xyz.mean(axis=0)
        _, _, axes = np.linalg.svd(xyz - origin, full_matrices=False)
    u, v, normal = axes
    if np.abs((xyz - origin) @ normal).max() > tol:
        raise DomainError(f"the faces of CAD file '{shown}' are not in one plane")
    if np.cross(u, v) @ np.array([0.0, 0.0, 1.0]) < 0:  # keep y-up when looking down z
        v = -v
    fmt = lambda a: "(" + ", ".join(f"{c:.6g}" for c in a) + ")"  # noqa: E731
    note = (
        f"the part lies in a plane that is not z = const: meshed in the plane's own axes, "
        f"x along {fmt(u)}, y along {fmt(v)}, from {fmt(origin)}"
    )
    return (lambda x: np.stack([(x - origin) @ u, (x - origin) @ v], axis=-1)), note


def _face_domain(name: str, rings: list[np.ndarray]) -> Domain:
    outer = max(range(len(rings)), key=lambda k: abs(planar.signed_area(rings[k])))
    holes = [r.tolist() for k, r in enumerate(rings) if k != outer]
    try:
        return parse_domain(
            {"name": name, "outer": rings[outer].tolist(), "holes": holes},
            odd_boundary="error",
            duplicate_tolerance=0.0,
        )
    except DomainError as exc:
        raise DomainError(f"face '{printable(name)}': {exc}") from None
