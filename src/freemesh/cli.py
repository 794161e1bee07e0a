"""The ``freemesh`` command (CONTRACTS.md, "Command line").

Bad input never produces a traceback: it ends with exit status 2 and one line on standard error
starting ``error:``, and no output file is created or overwritten (outputs are written to a
temporary file and renamed into place, and the output path is checked before any work). Valid
input that cannot be processed ends with status 1 and one ``error:`` line (the error families
of :mod:`freemesh.errors`); so does a bug, whose traceback ``FREEMESH_DEBUG=1`` shows.
Warnings go to standard error, one line each, starting ``warning:``; they are printed only
once the input is accepted. Python's own warnings (numpy's overflow notes and the like) are not
printed unless ``FREEMESH_DEBUG=1``. Text from files is printed with control characters escaped
(:func:`freemesh.errors.printable`). An output never replaces an input (:func:`check_output_path`);
SIGTERM, like Ctrl-C, unwinds the process so that no temporary file is left; a closed standard
output (``freemesh quality m.json | head -1``) ends the command quietly with status 141.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import NoReturn

from freemesh import __version__
from freemesh.errors import FreeMeshError, InputError, MeshingError, exit_status, printable

#: Exit status of a command whose standard output was closed (128 + SIGPIPE, as a shell has it).
EXIT_BROKEN_PIPE = 141


class UsageError(InputError):
    """Bad input on the command line; reported as one ``error:`` line, exit status 2."""


class Terminated(BaseException):
    """SIGTERM (or SIGHUP), raised where the process is so that ``finally`` blocks run: the
    temporary file of an output being written is removed (:mod:`freemesh.io.files`)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # argparse prints usage over several lines
        raise UsageError(f"{message} (see '{self.prog} --help')")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="freemesh", description="Self-learning all-quad mesh generation.")
    parser.add_argument("--version", action="version", version=f"freemesh {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("mesh", help="mesh a domain with all quads (the learned policy)")
    p.add_argument("domain", type=Path, nargs="+", help="one input, or several (batch)")
    p.add_argument(
        "-o", "--output", type=Path, required=True, help="the mesh file; a directory for several"
    )
    p.add_argument(
        "--format",
        choices=["json", "msh", "vtu", "inp"],
        default="json",
        help="output format of a batch (default json)",
    )
    p.add_argument("--jobs", type=int, default=1, help="processes for a batch (default 1)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--model", type=Path, default=None, help="policy file (default: shipped)")
    p.add_argument("--seed", type=int, default=0)
    _size_arguments(p)
    _trust_argument(p)
    p.add_argument("--odd-boundary", choices=["split", "error"], default="split")
    p.add_argument(
        "--no-cleanup",
        dest="cleanup",
        action="store_false",
        help="keep the policy's mesh as it is (no topological clean-up)",
    )
    p.set_defaults(run=cmd_mesh)

    p = sub.add_parser("report", help="print the sweep tables (Table 7 / 8) from MLflow")
    p.add_argument("--sweep", choices=["threshold", "arch"], required=True)
    p.set_defaults(run=cmd_report)

    p = sub.add_parser("check", help="validate a geometry file and summarise it")
    p.add_argument("domain", type=Path)
    _size_arguments(p)
    _trust_argument(p)
    p.add_argument("--odd-boundary", choices=["split", "error"], default="split")
    p.set_defaults(run=cmd_check)

    p = sub.add_parser(
        "baseline", help="mesh a domain with Gmsh (Blossom, DelQuad, all-quad DelQuad)"
    )
    p.add_argument("domain", type=Path)
    p.add_argument("--method", choices=["blossom", "delquad", "fullquad"], required=True)
    p.add_argument("-o", "--output", type=Path, required=True)
    p.add_argument("--seed", type=int, default=0)
    _size_arguments(p)
    _trust_argument(p)
    p.set_defaults(run=cmd_baseline)

    p = sub.add_parser("quality", help="the seven mesh metrics of the paper (Table 4)")
    p.add_argument("mesh", type=Path)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=cmd_quality)

    p = sub.add_parser("plot", help="a PNG of a mesh coloured by element quality")
    p.add_argument("mesh", type=Path)
    p.add_argument("-o", "--output", type=Path, required=True)
    p.set_defaults(run=cmd_plot)

    p = sub.add_parser(
        "plots", help="Fig. 25 and Table 6 as PNGs from the pipeline's data files (offline)"
    )
    p.add_argument(
        "--data", type=Path, default=Path("data"), help="the pipeline's data folder (default data)"
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="the folder for the PNGs")
    p.add_argument(
        "--window", type=int, default=100, help="episodes of Fig. 25's running mean (default 100)"
    )
    p.set_defaults(run=cmd_plots)
    return parser


def _size_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--size",
        type=float,
        default=None,
        help="discretise every boundary curve at about this size (needed for CAD files)",
    )
    p.add_argument(
        "--size-min",
        type=float,
        default=None,
        help="smallest segment on curved boundaries (default size/8)",
    )
    p.add_argument(
        "--size-max", type=float, default=None, help="largest segment anywhere (default: the size)"
    )
    p.add_argument(
        "--feature-angle",
        type=float,
        default=None,
        metavar="DEG",
        help="with --size, a polygon's point stays a node where its outline turns by more "
        "than this (default 30); the outline is resampled along its path between them",
    )
    p.add_argument(
        "--keep-points",
        action="store_true",
        help="with --size, keep every given point of a polygon as a node",
    )
    p.add_argument(
        "--snap",
        type=float,
        default=None,
        metavar="TOL",
        help="snap regions' points and edges closer than TOL times the extent together "
        "(default 1e-6)",
    )


def _trust_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--trust-script",
        action="store_true",
        help="read a .geo file (a Gmsh script, which can run commands and write files) in a "
        "child process with a time and memory limit; refused without this flag",
    )


def main(argv: list[str] | None = None) -> int:
    with _library_warnings_hidden(), _termination_unwinds():
        try:
            args = build_parser().parse_args(argv)
            return int(args.run(args) or 0)
        except BrokenPipeError:
            return _stdout_closed()
        except KeyboardInterrupt:
            _error("interrupted")
            return 130
        except Terminated as exc:
            _error(f"terminated by signal {exc.signum}")
            return 128 + exc.signum
        except FreeMeshError as exc:
            _traceback_if_debugging()
            prefix = "meshing failed: " if isinstance(exc, MeshingError) else ""
            _error(prefix + str(exc))
            return exit_status(exc)
        except MemoryError:
            _traceback_if_debugging()
            _error("out of memory: the input asks for more than this machine has")
            return exit_status(MemoryError())
        except Exception as exc:
            _traceback_if_debugging()
            _error(f"internal error: {type(exc).__name__}: {exc}")
            return exit_status(exc)


@contextlib.contextmanager
def _library_warnings_hidden() -> Iterator[None]:
    """Python warnings from the libraries (numpy's overflow notes, meshio's, ...) are not
    FreeMesh's one-line warnings: hidden unless debugging."""
    with warnings.catch_warnings():
        if os.environ.get("FREEMESH_DEBUG") != "1":
            warnings.simplefilter("ignore")
        yield


@contextlib.contextmanager
def _termination_unwinds() -> Iterator[None]:
    """SIGTERM and SIGHUP raise :class:`Terminated` while a command runs (main thread only)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def unwind(signum: int, frame: object) -> None:
        raise Terminated(signum)

    before = {s: signal.signal(s, unwind) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)


def _stdout_closed() -> int:
    """Standard output went away (a pipe whose reader stopped): end quietly. Python would
    otherwise report the failed flush of its buffer at exit."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    return EXIT_BROKEN_PIPE


def _traceback_if_debugging() -> None:
    if os.environ.get("FREEMESH_DEBUG") == "1":
        import traceback

        traceback.print_exc()


def _error(message: str) -> None:
    with contextlib.suppress(OSError, ValueError):
        print(f"error: {printable(' '.join(message.split()))}", file=sys.stderr)


def _warn(messages: Iterable[str]) -> None:
    for w in messages:
        print(f"warning: {printable(' '.join(str(w).split()))}", file=sys.stderr)


def check_output_path(
    path: Path, allowed: tuple[str, ...], inputs: Iterable[Path | None] = ()
) -> None:
    """Refuse an output path before doing any work: a wrong extension, a missing or unwritable
    directory, a directory in its place, or one of ``inputs`` (the same file, also through a
    symbolic or hard link: an output never replaces an input)."""
    from freemesh.io.files import check_writable, same_file

    shown = printable(str(path))
    ext = path.suffix.lower()
    if ext not in allowed:
        raise UsageError(
            f"cannot write '{shown}': unknown format '{printable(ext) or '(none)'}' "
            f"(use one of {', '.join(allowed)})"
        )
    for source in inputs:
        if source is not None and same_file(path, source):
            raise UsageError(
                f"cannot write '{shown}': it is the input '{printable(str(source))}' "
                "(an output never replaces an input)"
            )
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        folder = printable(str(parent))
        raise UsageError(f"cannot write '{shown}': directory '{folder}' does not exist")
    if path.is_dir():
        raise UsageError(f"cannot write '{shown}': it is a directory")
    why = check_writable(parent)
    if why:
        raise UsageError(f"cannot write '{shown}': directory '{printable(str(parent))}' {why}")


def cmd_check(args: argparse.Namespace) -> int:
    from freemesh.geom.regions import RegionSet
    from freemesh.io.geometry_files import load_geometry

    geometry = load_geometry(
        args.domain, sizing(args), odd_boundary=args.odd_boundary, trust_script=args.trust_script
    )
    _warn(geometry.warnings)
    if isinstance(geometry, RegionSet):
        print(
            f"regions of '{printable(geometry.name)}': ok, {len(geometry.names)} region(s) in "
            f"{len(geometry.parts)} part(s)"
        )
        for k, part in enumerate(geometry.parts):
            region = printable(geometry.names[geometry.part_region[k]])
            print(f"part {k + 1}, region '{region}':")
            _summary(part)
        parts = list(geometry.parts)
    else:
        print(f"domain '{printable(geometry.name)}': ok")
        _summary(geometry)
        parts = [geometry]
    if args.size is None:
        _suggest_size(parts)
    return 0


def _suggest_size(parts: list) -> None:
    """Without ``--size``: the size :func:`freemesh.geom.discretise.suggested_size` gives the
    whole geometry (its median segment, held to 200-20,000 quads), as a line to copy."""
    import math

    import numpy as np

    from freemesh.geom.discretise import suggested_size

    area = float(sum(p.area for p in parts))
    h = suggested_size(area, np.concatenate([p.segment_lengths() for p in parts]))
    if math.isfinite(h):
        print(f"suggested size: --size {h:g} (about {area / h / h:,.0f} quads)")


def _summary(domain) -> None:
    import numpy as np

    lengths = domain.segment_lengths()
    print(
        f"  outer ring: {len(domain.outer)} points; holes: {len(domain.holes)}"
        + (f" ({', '.join(str(len(h)) for h in domain.holes)} points)" if domain.holes else "")
    )
    print(f"  boundary edges: {domain.n_boundary_edges}; area: {domain.area:.6g}")
    print(
        f"  segment length: min {lengths.min():.4g}, median {float(np.median(lengths)):.4g}, "
        f"max {lengths.max():.4g}"
    )


def cmd_mesh(args: argparse.Namespace) -> int:
    from freemesh.api import mesh_input
    from freemesh.io.mesh_files import SUPPORTED_EXTENSIONS

    if len(args.domain) > 1:
        return _mesh_batch(args)
    (source,) = args.domain
    check_output_path(args.output, SUPPORTED_EXTENSIONS, inputs=(source, args.model))
    meshed = mesh_input(
        source,
        sizing(args),
        model=args.model,
        seed=args.seed,
        cleanup=args.cleanup,
        odd_boundary=args.odd_boundary,
        trust_script=args.trust_script,
        accepted=lambda geometry: _warn(geometry.warnings),
    )
    meshed.mesh.write(args.output)
    return 0


def sizing(args: argparse.Namespace):
    """``--size`` with its bounds and the options of resampling (:class:`freemesh.geom.
    discretise.Sizing`), ``--snap`` alone (a bare ``Snapping``), or None."""
    from freemesh.geom.discretise import Sizing, Snapping

    snap = {} if args.snap is None else {"snap": args.snap}
    if args.size is None:
        if args.size_min is not None or args.size_max is not None:
            raise UsageError("--size-min and --size-max need --size")
        if args.feature_angle is not None or args.keep_points:
            raise UsageError("--feature-angle and --keep-points need --size")
        return Snapping(**snap) if snap else None
    angle = {} if args.feature_angle is None else {"feature_angle": args.feature_angle}
    return Sizing(args.size, args.size_min, args.size_max, keep_points=args.keep_points,
                  **angle, **snap)  # fmt: skip


def _mesh_batch(args: argparse.Namespace) -> int:
    """Several inputs into the directory ``-o``: every target checked (not an input, a writable
    directory, no two inputs writing one file) and the policy read before any input is meshed."""
    from collections import Counter

    from freemesh import batch
    from freemesh.api import load_policy
    from freemesh.io.files import same_file

    out = args.output
    shown = printable(str(out))
    if out.exists() and not out.is_dir():
        raise UsageError(f"cannot write into '{shown}': several inputs need -o to name a directory")
    if args.jobs < 1:
        raise UsageError(f"--jobs must be at least 1, not {args.jobs}")
    counts = Counter(p.stem for p in args.domain)
    twice = sorted(stem for stem, n in counts.items() if n > 1)
    if twice:
        raise UsageError(f"two inputs would both write '{printable(twice[0])}.{args.format}'")
    size = sizing(args)
    targets = [out / f"{p.stem}.{args.format}" for p in args.domain]
    inputs = [*args.domain, *([args.model] if args.model else [])]
    for target in targets:
        hit = next((p for p in inputs if same_file(target, p)), None)
        if hit is not None:
            raise UsageError(
                f"cannot write '{printable(str(target))}': it is the input "
                f"'{printable(str(hit))}' (an output never replaces an input)"
            )
    if args.model:
        load_policy(args.model)  # a damaged policy is bad input, not a failure per domain
    _output_folder(out)
    jobs = [
        batch.Job(
            p,
            target,
            size,
            args.model,
            args.seed,
            args.cleanup,
            args.odd_boundary,
            args.trust_script,
        )
        for p, target in zip(args.domain, targets, strict=True)
    ]
    return batch.run(jobs, args.jobs, args.quiet)


def cmd_baseline(args: argparse.Namespace) -> int:
    """Gmsh on the boundary ``freemesh mesh`` would mesh: with ``--size`` any geometry file
    discretised by the same rule; without it a domain's points exactly as given (an odd
    boundary stays odd: Gmsh needs no parity)."""
    from freemesh.assess.baselines import gmsh_geometry_mesh, load_as_given
    from freemesh.io.geometry_files import load_geometry
    from freemesh.io.mesh_files import SUPPORTED_EXTENSIONS, write_mesh

    check_output_path(args.output, SUPPORTED_EXTENSIONS, inputs=(args.domain,))
    size = sizing(args)
    if size is None and args.domain.suffix.lower() == ".json":
        geometry = load_as_given(args.domain)
    else:
        geometry = load_geometry(
            args.domain, size, odd_boundary="keep", trust_script=args.trust_script
        )
    _warn(geometry.warnings)
    mesh = gmsh_geometry_mesh(geometry, args.method, seed=args.seed)
    write_mesh(mesh, args.output)
    return 0


def cmd_quality(args: argparse.Namespace) -> int:
    from freemesh.assess.metrics import mesh_quality
    from freemesh.io.mesh_files import read_mesh

    quality = mesh_quality(read_mesh(args.mesh))
    if args.json:
        print(json.dumps(quality, allow_nan=False))
        return 0
    width = max(len(k) for k in quality)
    for key, value in quality.items():
        shown = "-" if value is None else (f"{value:.4f}" if isinstance(value, float) else value)
        print(f"{key:<{width}}  {shown}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from freemesh.pipeline.sweep_tables import sweep_table

    try:
        table = sweep_table(args.sweep)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    name = "Table 7 (extraction threshold)" if args.sweep == "threshold" else "Table 8 (FNN)"
    print(f"{name}, averages over the evaluation domains; ours from MLflow, the paper's beside")
    print(table.to_string(float_format=lambda v: f"{v:.3f}"))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from freemesh.assess.plot import plot_mesh
    from freemesh.io.mesh_files import read_mesh

    check_output_path(args.output, (".png",), inputs=(args.mesh,))
    plot_mesh(read_mesh(args.mesh), args.output)
    return 0


def _output_folder(out: Path) -> None:
    """``out`` as a folder to write into: made when missing, refused when it cannot be
    written (before anything is computed)."""
    from freemesh.io.files import check_writable

    shown = printable(str(out))
    if out.is_dir():
        why = check_writable(out)
        if why:
            raise UsageError(f"cannot write into '{shown}': the directory {why}")
        return
    try:
        out.mkdir(parents=True)
    except OSError as exc:
        raise UsageError(f"cannot create directory '{shown}': {exc.strerror}") from None


def cmd_plots(args: argparse.Namespace) -> int:
    """The pipeline's training figures into the folder ``-o`` (made if missing), each from its
    data file; a figure whose data is missing is left out with a warning."""
    from freemesh.assess.figures import FILES, available, write_figures

    data, out = args.data, args.output
    shown = printable(str(data))
    if not data.is_dir():
        raise UsageError(f"no data folder '{shown}' (run the pipeline: dvc repro, dvc exp run)")
    if not available(data):
        raise UsageError(f"'{shown}' holds none of {', '.join(FILES.values())}")
    if args.window < 1:
        raise UsageError(f"--window must be at least 1, not {args.window}")
    if out.exists() and not out.is_dir():
        raise UsageError(f"cannot write into '{printable(str(out))}': it is not a directory")
    _output_folder(out)
    for name in FILES:
        check_output_path(out / name, (".png",))
    written, missing = write_figures(data, out, args.window)
    _warn(missing)
    for path in written:
        print(printable(str(path)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
