"""Oracle for the compiled step loop (issue 19): mesh the paper's D1-D10 and the project's
domains with the shipped policy, seed 0, through the Python step loop and the compiled one in
one process, and compare the meshes (a hash of nodes and quads), the seven metrics and the time.

    python benchmarks/step_loop_oracle.py [--paths python,compiled] [--sets paper,domains]
        [--repeats 1] [--record FILE.json] [--against FILE.json]

``--record`` writes the per-domain results of the first path; ``--against`` compares every path
with such a record (made by an earlier commit). Time-weighted speed is total quads over total
seconds per set (warm: one warm-up mesh first).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np

from freemesh.assess.evaluation import SEVEN
from freemesh.assess.metrics import mesh_quality
from freemesh.errors import MeshingError
from freemesh.extraction import mesher
from freemesh.extraction.mesher import MesherConfig
from freemesh.extraction.policy import load_shipped_policy
from freemesh.extraction.regions import mesh_geometry
from freemesh.io.domain_files import load_domain

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parents[0] / "shared" / "benchmarks" / "paper_domains"
if not SHARED.is_dir():
    SHARED = Path("/work/shared/benchmarks/paper_domains")


def domain_sets() -> dict[str, list[Path]]:
    paper = [SHARED / f"D{i}.json" for i in range(1, 11)]
    mine = sorted((ROOT / "domains").glob("*.json"))
    return {"paper": paper, "domains": mine}


def digest(mesh) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.nodes, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.quads, dtype=np.int64).tobytes())
    return h.hexdigest()[:16]


def run(paths: list[Path], policy, cfg: MesherConfig, repeats: int) -> dict:
    out = {}
    for p in paths:
        domain = load_domain(p)
        best = None
        for _ in range(repeats):
            t0 = time.perf_counter()
            try:
                mesh = mesh_geometry(domain, policy, cfg, seed=0)
            except MeshingError as exc:
                out[p.stem] = {"ok": False, "error": str(exc)[:200]}
                break
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        else:
            q = mesh_quality(mesh)
            out[p.stem] = {
                "ok": True,
                "hash": digest(mesh),
                "quads": len(mesh.quads),
                "seconds": best,
                "steps": mesh.meta.get("steps"),
                **{m: q[m] for m in SEVEN},
            }
    return out


def summary(res: dict) -> dict:
    ok = [r for r in res.values() if r["ok"]]
    quads = sum(r["quads"] for r in ok)
    secs = sum(r["seconds"] for r in ok)
    return {
        "meshed": f"{len(ok)}/{len(res)}",
        "quads": quads,
        "seconds": secs,
        "el_per_s": quads / secs if secs else 0.0,
        **{m: float(np.mean([r[m] for r in ok])) for m in SEVEN},
    }


def compare(name: str, ref: dict, res: dict) -> None:
    same = [k for k in ref if k in res and res[k].get("hash") == ref[k].get("hash")]
    diff = [k for k in ref if k not in same]
    print(f"  {name}: identical {len(same)}/{len(ref)}; differ: {', '.join(diff) or '-'}")
    a, b = summary(ref), summary(res)
    for m in SEVEN:
        rel = (b[m] - a[m]) / abs(a[m]) if a[m] else 0.0
        flag = "" if abs(rel) <= 0.005 else "  <-- over 0.5 %"
        print(f"    {m:>16}: {a[m]:.4f} -> {b[m]:.4f} ({100 * rel:+.2f} %){flag}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--paths", default="python,compiled")
    ap.add_argument("--sets", default="paper,domains")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--record", type=Path)
    ap.add_argument("--against", type=Path)
    args = ap.parse_args()
    policy = load_shipped_policy()
    cfg = MesherConfig()
    sets = {k: v for k, v in domain_sets().items() if k in args.sets.split(",")}
    paths = args.paths.split(",")
    warm = load_domain(sets[next(iter(sets))][0])
    results: dict[str, dict[str, dict]] = {}
    for path in paths:
        mesher.STEP_LOOP = path
        mesh_geometry(warm, policy, cfg, seed=0)  # compile / load the caches
        results[path] = {s: run(ps, policy, cfg, args.repeats) for s, ps in sets.items()}
    print(f"{'set':>8} {'path':>10} {'meshed':>7} {'quads':>7} {'s':>8} {'el/s':>8}")
    for s in sets:
        for path in paths:
            sm = summary(results[path][s])
            print(
                f"{s:>8} {path:>10} {sm['meshed']:>7} {sm['quads']:>7} {sm['seconds']:8.2f} "
                f"{sm['el_per_s']:8.0f}"
            )
    if args.record:
        args.record.write_text(json.dumps(results[paths[0]], indent=1))
    ref = json.loads(args.against.read_text()) if args.against else results[paths[0]]
    for s in sets:
        print(f"{s}:")
        for path in paths if args.against else paths[1:]:
            compare(path, ref[s], results[path][s])


if __name__ == "__main__":
    main()
