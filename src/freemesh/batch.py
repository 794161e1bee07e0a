"""Meshing many inputs in one command (CONTRACTS.md: ``freemesh mesh IN... -o DIR --format
json|msh|vtu|inp [--jobs N]``): one output per input, named by its stem, in ``DIR``.

Each input is meshed as ``freemesh mesh IN -o DIR/STEM.FORMAT`` would mesh it; one that fails
gets its own ``error:`` line (and no output file) and the others go on. With ``jobs`` above one
the inputs are meshed in separate processes. A progress bar (tqdm, on standard error) runs when
standard error is a terminal and not ``quiet``; one line per input is printed as it finishes.
Interrupted (Ctrl-C, SIGTERM), the worker processes are stopped too, each removing the
temporary file of the output it was writing.
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from freemesh.errors import FreeMeshError, MeshingError, one_line, printable
from freemesh.geom.discretise import Sizing


@dataclass(frozen=True)
class Job:
    """One input and where its mesh goes, with the meshing options."""

    source: Path
    target: Path
    size: Sizing | float | None
    model: Path | None
    seed: int
    cleanup: bool
    odd_boundary: str
    trust_script: bool = False


def mesh_one(job: Job, announce: bool = False) -> tuple[bool, str]:
    """Mesh one input: (succeeded, the line to print); ``announce``: say so on standard error
    when the kernels compile first (:func:`freemesh.geom.kernel_cache.compile_announced`)."""
    import time

    from freemesh.api import mesh_input

    t0 = time.perf_counter()
    source = printable(str(job.source))
    try:
        mesh, domain = mesh_input(
            job.source,
            job.size,
            model=job.model,
            seed=job.seed,
            cleanup=job.cleanup,
            odd_boundary=job.odd_boundary,
            trust_script=job.trust_script,
            announce=announce,
        )
        mesh.write(job.target)
    except FreeMeshError as exc:
        prefix = "meshing failed: " if isinstance(exc, MeshingError) else ""
        return False, f"error: {source}: {prefix}{one_line(exc)}"
    except MemoryError:
        return False, f"error: {source}: out of memory"
    except Exception as exc:  # one bad input must not stop the others
        return False, f"error: {source}: internal error: {type(exc).__name__}: {one_line(exc)}"
    warn = "".join(f" (warning: {one_line(w)})" for w in domain.warnings)
    return True, (
        f"ok: {source} -> {printable(str(job.target))}: {len(mesh.quads)} quads, "
        f"{time.perf_counter() - t0:.2f} s{warn}"
    )


def run(jobs: list[Job], workers: int = 1, quiet: bool = False) -> int:
    """Mesh every job; 0 when all succeeded, 1 when any failed."""
    from tqdm import tqdm

    from freemesh.geom.kernel_cache import compiled_already

    total = len(jobs)
    if not compiled_already() and jobs:
        # The first input compiles the kernels (with its note) before any worker starts, so
        # that the workers load them instead of compiling them side by side.
        first = mesh_one(jobs[0], announce=True)
        jobs = jobs[1:]
    else:
        first = None
    bar = tqdm(total=total, unit="input", file=sys.stderr,
               disable=quiet or not sys.stderr.isatty())  # fmt: skip
    failed = 0

    def report(result: tuple[bool, str]) -> None:
        nonlocal failed
        ok, line = result
        failed += not ok
        bar.write(line, file=sys.stdout if ok else sys.stderr)
        bar.update(1)

    try:
        if first is not None:
            report(first)
        if workers > 1 and len(jobs) > 1:
            pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)))
            try:
                for result in pool.map(mesh_one, jobs):
                    report(result)
            except BaseException:
                _stop(pool)
                raise
            pool.shutdown()
        else:
            for job in jobs:
                report(mesh_one(job))
    finally:
        bar.close()
    return 1 if failed else 0


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop the workers of an interrupted batch: SIGTERM unwinds each (the command line's
    handler, inherited), so the output it was writing leaves no temporary file."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    for proc in processes:
        proc.join(timeout=5)
        if proc.is_alive():
            proc.kill()
