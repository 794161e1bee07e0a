"""Start-up of a ``freemesh mesh`` process against a ``freemesh baseline --method delquad``
process on the paper's domains D1-D10 (issue 19's target: within 1.5x on each), with the
import time of the command line and the API and the cost of loading the kernels' cache.

    python benchmarks/startup.py [--repeats 3] [--domains D1 D2 ...]

Each process is timed from start to exit (wall time, best of ``--repeats``), one at a time.
The kernels' cache is made warm first (one ``freemesh mesh`` of D1, which compiles them once
after an install or an edit of a kernel file). The cache load is measured in a fresh
interpreter: the first meshing of D1 after the imports minus the second one in the same
process, split into numba's loads of cached functions and its compilations of what it does
not cache. The paper's domains are looked for in ``benchmarks/paper_domains`` of the shared
folder (:func:`freemesh.io.places.shared_dir`); without them the script says so and stops.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET = 1.5  # issue 19: a freemesh process within 1.5x of the DelQuad process
CACHE_TARGET = 0.3  # seconds, the kernels' cache loaded


def launcher() -> list[str]:
    """The ``freemesh`` console script of this interpreter (as a user runs it), or
    ``python -m freemesh.cli``."""
    script = Path(sys.executable).parent / "freemesh"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "freemesh.cli"]


def wall(argv: list[str], repeats: int) -> tuple[float, float]:
    """The best wall time of ``repeats`` runs of ``argv`` (each must succeed), and the CPU
    time (user + system) of that run: on a busy machine the CPU time varies less."""
    best = (float("inf"), float("inf"))
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run(argv, capture_output=True, text=True, check=False)
        took = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if done.returncode != 0:
            raise SystemExit(f"{' '.join(argv)} failed ({done.returncode}): {done.stderr.strip()}")
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        best = min(best, (took, cpu))
    return best


def import_time(modules: str) -> float:
    """Seconds of ``python -X importtime -c 'import MODULES'``: the cumulative times of the
    top-level imports of the package (``freemesh``, ``freemesh.cli``, ...), everything they
    import included; the interpreter's own start-up (``site``) left out."""
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", f"import {modules}"],
        capture_output=True,
        text=True,
        check=True,
    )
    total = 0
    for line in done.stderr.splitlines():
        parts = line.split("|")
        top = len(parts) == 3 and not parts[2].startswith("  ")
        if top and parts[1].strip().isdigit() and parts[2].strip().split(".")[0] == "freemesh":
            total += int(parts[1])
    return total / 1e6


def probe(path: Path) -> dict:
    """In this (fresh) interpreter: the imports, the first compiled call, and the first and
    second meshing of ``path``, with numba's cache loads and compilations counted."""
    t0 = time.perf_counter()
    from numba.core import caching, dispatcher

    t_numba = time.perf_counter() - t0
    hits: list[bool] = []
    calls: list[tuple[str, float, bool]] = []  # (function, seconds, loaded from the cache)
    load_overload, compile_ = caching.Cache.load_overload, dispatcher.Dispatcher.compile
    depth = [0]

    def timed_load(self, sig, target_context):
        out = load_overload(self, sig, target_context)
        hits.append(out is not None)
        return out

    def timed_compile(self, sig):
        depth[0] += 1
        before, t = len(hits), time.perf_counter()
        try:
            return compile_(self, sig)
        finally:
            depth[0] -= 1
            if depth[0] == 0:
                fn, took = self.py_func, time.perf_counter() - t
                name = f"{fn.__module__}.{fn.__qualname__}"
                calls.append((name, took, any(hits[before:])))

    caching.Cache.load_overload = timed_load
    dispatcher.Dispatcher.compile = timed_compile
    t0 = time.perf_counter()
    import freemesh.api as api
    from freemesh.extraction import kernels

    t_import = time.perf_counter() - t0
    domain = api.as_domain(path)
    t0 = time.perf_counter()
    kernels.loop_angles(domain.outer)  # the first compiled call a meshing makes
    t_first_call = time.perf_counter() - t0
    t0 = time.perf_counter()
    api.mesh_domain(domain, api.load_policy())
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    mesh = api.mesh_domain(domain, api.load_policy())
    second = time.perf_counter() - t0
    return {
        "numba_import": t_numba,
        "api_import": t_import,
        "first_call": t_first_call,
        "first": first,
        "second": second,
        "quads": len(mesh.quads),
        "loads": [(n, t) for n, t, hit in calls if hit],
        "misses": hits.count(False),
        "compiled": [(n, t) for n, t, hit in calls if not hit],
    }


def run_probe(path: Path) -> dict:
    done = subprocess.run(
        [sys.executable, __file__, "--probe", str(path)], capture_output=True, text=True
    )
    if done.returncode != 0:
        raise SystemExit(f"the cache probe failed: {done.stderr.strip()}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--domains", nargs="+", default=[f"D{i}" for i in range(1, 11)])
    ap.add_argument("--probe", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.probe is not None:
        print(json.dumps(probe(args.probe)))
        return
    from freemesh.io.places import shared_dir

    folder = shared_dir() / "benchmarks" / "paper_domains"
    if not folder.is_dir():
        print(f"skipped: the paper domains are not at {folder} (set FREEMESH_SHARED)")
        return
    paths = [folder / f"{name}.json" for name in args.domains]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise SystemExit(f"no such domain: {', '.join(missing)}")
    freemesh = launcher()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        wall([*freemesh, "mesh", str(paths[0]), "-o", str(out / "warm.json")], 1)  # compiled

        print("== imports (python -X importtime, top-level cumulative) ==")
        for modules in ("freemesh.cli", "freemesh.api", "freemesh.cli, freemesh.api"):
            print(f"  import {modules:<26} {import_time(modules):6.3f} s")
        for argv, what in (
            ([sys.executable, "-c", "pass"], "python -c pass"),
            ([sys.executable, "-c", "import freemesh.cli"], "python -c 'import freemesh.cli'"),
            ([*freemesh, "--help"], "freemesh --help"),
        ):
            print(f"  {what:<33} {wall(argv, args.repeats)[0]:6.3f} s wall")

        p = run_probe(paths[0])
        compiled = sum(t for _, t in p["compiled"])
        loaded = sum(t for _, t in p["loads"])
        overhead = p["first"] - p["second"]
        print(f"\n== kernels' cache, warm, {paths[0].stem} in a fresh interpreter ==")
        print(f"  import numba (and numpy)      {p['numba_import']:6.3f} s")
        print(f"  import freemesh.api + kernels {p['api_import']:6.3f} s")
        print(f"  first compiled call           {p['first_call']:6.3f} s (numba start-up, 1 load)")
        print(f"  first meshing                 {p['first']:6.3f} s")
        print(f"  second meshing                {p['second']:6.3f} s")
        print(
            f"  cache load (first - second + first call) {overhead + p['first_call']:6.3f} s "
            f"(target < {CACHE_TARGET} s)"
        )
        print(
            f"  {len(p['loads'])} cached functions loaded ({loaded:.3f} s, "
            f"{p['misses']} cache misses); {len(p['compiled'])} compilations numba does not "
            f"cache ({compiled:.3f} s):"
        )
        for name, t in p["compiled"]:
            print(f"      compiled {name:<70} {t:6.3f} s")
        for name, t in p["loads"]:
            print(f"      loaded   {name:<70} {t:6.3f} s")

        print(f"\n== process wall time, best of {args.repeats} ==")
        print(f"  {'domain':<7} {'freemesh mesh':>20} {'baseline delquad':>20} {'ratio':>7}")
        print(f"  {'':<7} {'wall':>9} {'cpu':>10} {'wall':>9} {'cpu':>10} {'wall':>7} {'cpu':>6}")
        ratios = []
        for path in paths:
            ours = wall([*freemesh, "mesh", str(path), "-o", str(out / "f.json")], args.repeats)
            gmsh = [*freemesh, "baseline", str(path), "--method", "delquad"]
            theirs = wall([*gmsh, "-o", str(out / "g.json")], args.repeats)
            ratio = ours[0] / theirs[0]
            ratios.append(ratio)
            mark = "" if ratio <= TARGET else f"  > {TARGET}x"
            print(
                f"  {path.stem:<7} {ours[0]:7.3f} s {ours[1]:8.3f} s {theirs[0]:7.3f} s "
                f"{theirs[1]:8.3f} s {ratio:6.2f}x {ours[1] / theirs[1]:5.2f}x{mark}"
            )
        within = sum(r <= TARGET for r in ratios)
        print(f"  within {TARGET}x: {within} of {len(ratios)}; worst {max(ratios):.2f}x")


if __name__ == "__main__":
    main()
