"""Stress run: ``freemesh mesh`` on many random polygons, and what became of each.

The polygons come from :mod:`freemesh.geom.generate` (seeded numpy/shapely generators of the
kinds the property tests draw, and harder ones): star polygons, random-walk polyominoes (with
the walk's holes), blobs with 1-3 holes, ellipses with very sharp narrow teeth, two discs joined
by a thin neck, and polygons whose boundary spacing varies tenfold. Polygon ``i`` is of kind
``KINDS[i % 6]`` (or of the ``--kinds`` given) with seed ``--seed * 1,000,000 + i``, so every
one can be rebuilt from its kind and seed. Each is a valid domain by shapely's checks.

Each polygon is meshed as ``freemesh mesh`` does (the domain parsed by the loader, the shipped
policy, the ladder of mesher settings, clean-up) in a worker process, so that a hang can be
killed (``--timeout`` seconds per polygon; the worker is then replaced) and a crash is
contained. The outcome is one of

* ``meshed``  — and the mesh checked: all-quad, no non-convex quad (``mesh_quality``), every
  boundary point of the domain a node, the mesh's boundary edges (used by one quad) exactly the
  domain's segments, no edge used by more than two quads, area equal to the domain's
  (relative 1e-9);
* ``invalid`` — a mesh came back but failed a check above (the message says which);
* ``refused`` — the loader raised an InputError (``freemesh mesh`` would exit 2);
* ``gave up`` — MeshingError (``freemesh mesh`` would exit 1: a defect);
* ``timeout`` — killed after ``--timeout`` seconds;
* ``crash``   — any other exception (its type, text and where), or the worker died.

A worker meshes a small rectangle twice (once out of work, so that it is quadrangulated)
before its first polygon, so that the process's start-up
(imports, the compiled kernels loaded from their cache) is not counted in a polygon's time.

Printed: counts per kind and outcome, the 10 slowest meshes per 1,000 quads, and issue 8's
targets checked. Written to ``--out`` (default ``stress-out``): ``polygons.csv``, one row per
polygon (kind, seed, points, holes, outcome, seconds, quads, seconds per 1,000 quads, rung,
message), and ``failed/<kind>-<seed>.json`` for every polygon not meshed, in the native domain
form, to replay with ``freemesh mesh failed/neck-7.json -o out.json``.

    python benchmarks/stress.py [--count 1000] [--seed 0] [--timeout 60] [--jobs 1]
        [--kinds star walk holes spikes neck uneven] [--out DIR]

``--jobs 2`` runs two workers; do not ask for more than the machine's cores.
"""

from __future__ import annotations

import argparse
import csv
import json
import multiprocessing as mp
import os
import sys
import time
import traceback
from collections import Counter
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

import numpy as np

from freemesh.geom.generate import KINDS, random_domain

OUTCOMES = ("meshed", "invalid", "refused", "gave up", "timeout", "crash")

#: Issue 8's target: no polygon slower than this many seconds per 1,000 quads.
MAX_SECONDS_PER_1000 = 10.0


# ---------------------------------------------------------------------------------------------
# In the worker


def check_mesh(mesh, domain) -> list[str]:
    """What is wrong with ``mesh`` as an all-quad mesh of ``domain`` (empty when nothing)."""
    from freemesh.assess.metrics import mesh_quality
    from freemesh.geom.mesh import mesh_edges

    problems = []
    q = mesh_quality(mesh)
    if q["triangles"] or not q["quads"]:
        problems.append(f"not all-quad ({q['quads']} quads, {q['triangles']} triangles)")
    if q["non_convex_quads"]:
        problems.append(f"{q['non_convex_quads']} non-convex quads")
    # The loader keeps every given point bit for bit, so an exact match is the right test.
    index = {tuple(p): i for i, p in enumerate(mesh.nodes.tolist())}
    missing = sum(tuple(p) not in index for p in domain.boundary_points.tolist())
    if missing:
        problems.append(f"{missing} boundary points are not nodes")
    edges, counts = mesh_edges(mesh.quads)
    if (counts > 2).any():
        problems.append(f"{int((counts > 2).sum())} edges shared by more than two quads")
    # The mesh's boundary must be the domain's segments, each one quad side, and nothing else.
    outside = {tuple(e) for e in edges[counts == 1].tolist()}
    segments = set()
    for ring in domain.rings:
        ids = [index.get(tuple(p), -1) for p in ring.tolist()]
        segments |= {tuple(sorted(e)) for e in zip(ids, ids[1:] + ids[:1], strict=True)}
    if segments != outside:
        problems.append(
            f"{len(segments - outside)} domain segments are not boundary edges of the mesh, "
            f"{len(outside - segments)} boundary edges of the mesh are not domain segments"
        )
    area = mesh.area()
    if abs(area - domain.area) > 1e-9 * abs(domain.area):
        problems.append(f"area {area:.12g}, the domain's {domain.area:.12g}")
    return problems


def mesh_one(data: dict[str, Any], policy) -> dict[str, Any]:
    """``freemesh mesh`` on one domain object, as a result row (no exception escapes)."""
    from freemesh.errors import InputError, MeshingError, one_line
    from freemesh.extraction.attempts import mesh_until_done
    from freemesh.extraction.mesher import MesherConfig
    from freemesh.geom.domain import parse_domain

    t0 = time.perf_counter()
    out: dict[str, Any] = {"quads": None, "seconds": None, "rung": None, "message": ""}
    try:
        domain = parse_domain(data, default_name=data.get("name", "domain"))
        mesh = mesh_until_done(domain, policy, MesherConfig())
    except InputError as exc:
        out |= {"outcome": "refused", "message": one_line(exc)}
    except MeshingError as exc:
        out |= {"outcome": "gave up", "message": one_line(exc)}
    except Exception as exc:
        where = traceback.extract_tb(exc.__traceback__)[-1]
        out |= {
            "outcome": "crash",
            "message": f"{type(exc).__name__}: {one_line(exc)} "
            f"(at {Path(where.filename).name}:{where.lineno})",
        }
    else:
        problems = check_mesh(mesh, domain)
        out |= {
            "outcome": "invalid" if problems else "meshed",
            "message": "; ".join(problems),
            "quads": len(mesh.quads),
            "seconds": float(mesh.meta["seconds"]),
            "rung": mesh.meta.get("attempt"),
            "quadrangulated": mesh.meta.get("quadrangulated", 0),
        }
    out["wall"] = time.perf_counter() - t0
    if out["seconds"] is None:
        out["seconds"] = out["wall"]
    return out


def _serve(conn: Connection) -> None:
    """A worker: mesh the domains it is sent, one at a time, until it is sent None."""
    from freemesh.extraction.attempts import mesh_until_done
    from freemesh.extraction.mesher import MesherConfig
    from freemesh.extraction.policy import load_shipped_policy
    from freemesh.io.domain_files import parse_domain

    policy = load_shipped_policy()
    # Start-up (imports, loading the compiled kernels from their cache: about 1 s) is a cost
    # per process, not per polygon: two small meshes first, so that it is not counted, the
    # second out of work at once so that it loads the quadrangulation's kernels too.
    warm = parse_domain(
        [[x, 0] for x in range(6)] + [[6, y] for y in range(3)]
        + [[6 - x, 3] for x in range(6)] + [[0, 3 - y] for y in range(3)]
    )  # fmt: skip
    mesh_until_done(warm, policy)
    mesh_until_done(warm, policy, MesherConfig(steps_per_quad=0, max_steps_extra=0))
    conn.send("ready")
    while True:
        task = conn.recv()
        if task is None:
            return
        conn.send(mesh_one(task, policy))


# ---------------------------------------------------------------------------------------------
# In the parent


class Worker:
    """A spawned worker process with its pipe, and the task it is working on."""

    def __init__(self, ctx) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        if not self.conn.poll(120) or self.conn.recv() != "ready":
            self.kill()
            raise RuntimeError("a worker process did not start")
        self.task: dict[str, Any] | None = None
        self.started = 0.0

    def send(self, task: dict[str, Any]) -> None:
        self.task, self.started = task, time.perf_counter()
        self.conn.send(task["data"])

    def kill(self) -> None:
        """End this worker's own process (by its handle, nothing else)."""
        self.proc.kill()
        self.proc.join(10)
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.proc.join(10)
        if self.proc.is_alive():
            self.kill()


def run_all(tasks: list[dict[str, Any]], jobs: int, timeout: float, report) -> None:
    """Mesh every task's domain on ``jobs`` workers; ``report(task, result)`` for each."""
    ctx = mp.get_context("spawn")
    todo = list(reversed(tasks))
    workers = [Worker(ctx) for _ in range(min(jobs, len(tasks)))]
    try:
        for w in workers:
            if todo:
                w.send(todo.pop())
        while any(w.task is not None for w in workers):
            busy = [w for w in workers if w.task is not None]
            now = time.perf_counter()
            left = min(w.started + timeout - now for w in busy)
            ready = wait([w.conn for w in busy], timeout=max(0.0, left))
            for i, w in enumerate(workers):
                if w.task is None:
                    continue
                result = None
                if w.conn in ready:
                    try:
                        result = w.conn.recv()
                    except (EOFError, OSError):
                        w.proc.join(10)
                        result = {
                            "outcome": "crash",
                            "message": f"worker died (exit code {w.proc.exitcode})",
                        }
                elif time.perf_counter() - w.started >= timeout:
                    result = {"outcome": "timeout", "message": f"killed after {timeout:g} s"}
                if result is None:
                    continue
                task = w.task
                if result["outcome"] in ("crash", "timeout") and "wall" not in result:
                    result |= {"wall": time.perf_counter() - w.started, "quads": None, "rung": None}
                    result["seconds"] = result["wall"]
                    w.kill()
                    w = workers[i] = Worker(ctx)
                w.task = None
                report(task, result)
                if todo:
                    w.send(todo.pop())
    finally:
        for w in workers:
            if w.task is None:
                w.stop()
            else:
                w.kill()


def make_tasks(count: int, seed: int, kinds: list[str]) -> list[dict[str, Any]]:
    tasks = []
    for i in range(count):
        kind = kinds[i % len(kinds)]
        s = seed * 1_000_000 + i
        data = random_domain(kind, s)
        tasks.append(
            {
                "index": i,
                "kind": kind,
                "seed": s,
                "points": len(data["outer"]) + sum(len(h) for h in data["holes"]),
                "holes": len(data["holes"]),
                "data": data,
            }
        )
    return tasks


FIELDS = [
    "kind",
    "seed",
    "points",
    "holes",
    "outcome",
    "seconds",
    "quads",
    "s_per_1000_quads",
    "rung",
    "quadrangulated",
    "wall",
    "message",
]


def print_summary(rows: list[dict[str, Any]], kinds: list[str], timeout: float) -> None:
    counts = Counter((r["kind"], r["outcome"]) for r in rows)
    print(f"\n{'kind':<8}" + "".join(f"{o:>9}" for o in OUTCOMES) + f"{'total':>8}")
    for kind in [*kinds, "all"]:
        mine = [r for r in rows if kind in ("all", r["kind"])]
        if kind == "all":
            cells = [sum(counts[(k, o)] for k in kinds) for o in OUTCOMES]
        else:
            cells = [counts[(kind, o)] for o in OUTCOMES]
        print(f"{kind:<8}" + "".join(f"{c:>9}" for c in cells) + f"{len(mine):>8}")

    meshed = [r for r in rows if r["outcome"] == "meshed" and r["quads"]]
    slow = sorted(meshed, key=lambda r: r["s_per_1000_quads"], reverse=True)[:10]
    print("\nslowest meshed, seconds per 1,000 quads:")
    print(
        f"  {'polygon':<18}{'points':>7}{'holes':>6}{'quads':>7}{'seconds':>9}{'s/1000q':>9}"
        f"{'rung':>5}"
    )
    for r in slow:
        print(
            f"  {r['kind'] + '-' + str(r['seed']):<18}{r['points']:>7}{r['holes']:>6}"
            f"{r['quads']:>7}{r['seconds']:>9.2f}{r['s_per_1000_quads']:>9.1f}{r['rung']:>5}"
        )
    if meshed:
        rates = np.array([r["s_per_1000_quads"] for r in meshed])
        print(
            f"  over all {len(meshed)} meshed: median {np.median(rates):.1f} s per 1,000 quads, "
            f"total {sum(r['seconds'] for r in meshed):.0f} s for "
            f"{sum(r['quads'] for r in meshed)} quads"
        )

    n = len(rows)
    bad = Counter(r["outcome"] for r in rows)
    over = sum(r["s_per_1000_quads"] > MAX_SECONDS_PER_1000 for r in meshed)
    print("\nissue 8 targets:")
    targets = [
        (
            "every polygon meshed validly or refused",
            bad["meshed"] + bad["refused"] == n,
            f"{bad['meshed']} meshed + {bad['refused']} refused of {n}",
        ),
        ("none gave up", bad["gave up"] == 0, f"{bad['gave up']} gave up"),
        (
            "none timed out, crashed or came back invalid",
            bad["timeout"] + bad["crash"] + bad["invalid"] == 0,
            f"{bad['timeout']} timeouts ({timeout:g} s), {bad['crash']} crashes, "
            f"{bad['invalid']} invalid",
        ),
        (
            f"none over {MAX_SECONDS_PER_1000:g} s per 1,000 quads",
            over == 0,
            f"{over} of {len(meshed)} meshed are slower",
        ),
    ]
    for what, ok, note in targets:
        print(f"  {'met    ' if ok else 'NOT met'}  {what} ({note})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per polygon")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (at most the cores)")
    ap.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS))
    ap.add_argument("--out", type=Path, default=Path("stress-out"))
    args = ap.parse_args(argv)
    if args.jobs < 1 or args.jobs > (os.cpu_count() or 1):
        ap.error(f"--jobs must be between 1 and the {os.cpu_count()} cores")

    t0 = time.perf_counter()
    tasks = make_tasks(args.count, args.seed, args.kinds)
    print(
        f"stress: {len(tasks)} polygons ({', '.join(args.kinds)}), seed {args.seed}, "
        f"timeout {args.timeout:g} s, {args.jobs} worker(s); generated in "
        f"{time.perf_counter() - t0:.1f} s",
        flush=True,
    )
    failed_dir = args.out / "failed"
    failed_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    csv_path = args.out / "polygons.csv"
    fh = csv_path.open("w", newline="")
    writer = csv.DictWriter(fh, fieldnames=FIELDS)
    writer.writeheader()

    def report(task: dict[str, Any], result: dict[str, Any]) -> None:
        quads = result.get("quads")
        row = {
            **{k: task[k] for k in ("kind", "seed", "points", "holes")},
            **{
                k: result.get(k)
                for k in ("outcome", "seconds", "quads", "rung", "quadrangulated", "wall")
            },
            "s_per_1000_quads": 1000 * result["seconds"] / quads if quads else None,
            "message": result.get("message", ""),
        }
        rows.append(row)
        writer.writerow(row)
        fh.flush()  # a long run can be watched, and survives an interrupt
        name = f"{task['kind']}-{task['seed']}"
        if row["outcome"] != "meshed":
            (failed_dir / f"{name}.json").write_text(json.dumps(task["data"]))
            print(
                f"  {name}: {row['outcome']} after {row['wall']:.1f} s: {row['message']}",
                flush=True,
            )
        if len(rows) % max(1, len(tasks) // 20) == 0:
            print(f"  [{len(rows)}/{len(tasks)}] {time.perf_counter() - t0:.0f} s", flush=True)

    try:
        run_all(tasks, args.jobs, args.timeout, report)
    finally:
        fh.close()
    print_summary(rows, args.kinds, args.timeout)
    print(
        f"\n{len(rows)} rows in {csv_path}; polygons not meshed in {failed_dir}/; "
        f"{time.perf_counter() - t0:.0f} s in all"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
