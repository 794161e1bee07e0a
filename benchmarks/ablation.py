"""The ablation on the paper's D1-D10: the shipped policy against the non-learned ones.

Each domain is meshed with the shipped policy (or ``--model``) and with each non-learned policy
of :mod:`freemesh.extraction.baseline_policies` (``constant``: always rule 3 at (1, 1), a unit
square on P0-Pr1; ``geometric``: the hand-written rule; ``random``: seeded normal weights of the
trained layers' spread), under every combination of the mesher's ``choose`` (``best``: the best
candidate by eq. 18 and its factors; ``first``: the first acceptable one in the policy's order)
and its clean-up (on/off) — the same path as ``freemesh mesh`` (``load_geometry``, then
``extraction.regions.mesh_geometry``: the ladder and the halving fallback, then the clean-up).
Prints one Markdown table, a row per (policy, choose, cleanup): domains finished, the seven
metrics of Table 4 (:func:`freemesh.assess.metrics.mesh_quality`) averaged over the domains that
row finished, the first-choice rate (the share of steps that took the policy's first proposal),
quads and seconds; then the learning gain in singularity and element quality against the
shipped policy with the same settings, over the domains both finished (positive: the learned
policy did better — fewer irregular nodes, higher quality).

    python benchmarks/ablation.py [--domains FILE ...] [--model POLICY.npz] [--seed 0]
        [--policies constant geometric random] [--json OUT.json]

Without ``--domains`` it takes ``../shared/benchmarks/paper_domains/D1.json .. D10.json`` and
stops with a message when they are absent.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

from freemesh.api import load_policy
from freemesh.assess.evaluation import HIGHER_IS_BETTER, SEVEN
from freemesh.assess.metrics import mesh_quality
from freemesh.errors import FreeMeshError
from freemesh.extraction.baseline_policies import BASELINE_POLICIES, baseline_policy
from freemesh.extraction.mesher import MesherConfig
from freemesh.extraction.regions import mesh_geometry
from freemesh.io.geometry_files import load_geometry
from freemesh.io.places import shared_dir

SHORT = {
    "singularity": "sing",
    "element_quality": "quality",
    "min_angle_dev": "min ang",
    "max_angle_dev": "max ang",
    "scaled_jacobian": "jacobian",
    "stretch": "stretch",
    "taper": "taper",
}


def one(path: Path, policy, choose: str, cleanup: bool) -> dict:
    """One meshing's figures, or ``ok: False`` with the error."""
    domain = load_geometry(path)
    t0 = time.perf_counter()
    try:
        mesh = mesh_geometry(domain, policy, MesherConfig(choose=choose, cleanup=cleanup))
    except FreeMeshError as exc:
        return {"domain": path.stem, "ok": False, "error": " ".join(str(exc).split())[:200]}
    q = mesh_quality(mesh)
    steps = mesh.meta.get("steps", 0)
    return {
        "domain": path.stem,
        "ok": q["triangles"] == 0,
        **{m: float(q[m]) for m in SEVEN},
        "quads": int(q["quads"]),
        "first_choice_rate": mesh.meta.get("first_choice", 0) / max(steps, 1),
        "seconds": time.perf_counter() - t0,
    }


def summarise(runs: list[dict], shipped: list[dict] | None) -> dict:
    ok = [r for r in runs if r["ok"]]
    out = {"finished": len(ok), "domains": len(runs)}
    for key in [*SEVEN, "first_choice_rate", "quads", "seconds"]:
        out[key] = float(np.mean([r[key] for r in ok])) if ok else float("nan")
    if shipped is not None:
        mine = {r["domain"]: r for r in ok}
        theirs = {r["domain"]: r for r in shipped if r["ok"]}
        both = sorted(set(mine) & set(theirs))
        for m in ("singularity", "element_quality"):
            sign = 1.0 if HIGHER_IS_BETTER[m] else -1.0
            diffs = [sign * (theirs[d][m] - mine[d][m]) for d in both]
            out[f"gain_{m}"] = float(np.mean(diffs)) if both else float("nan")
        out["both"] = len(both)
    return out


def table(results: dict) -> str:
    head = ["policy", "choose", "cleanup", "finished", *[SHORT[m] for m in SEVEN]]
    head += ["first choice", "quads", "s", "gain sing", "gain quality"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (policy, choose, cleanup), s in results.items():
        cells = [policy, choose, "on" if cleanup else "off", f"{s['finished']}/{s['domains']}"]
        cells += [f"{s[m]:.1f}" if m == "singularity" else f"{s[m]:.3f}" for m in SEVEN]
        cells += [f"{s['first_choice_rate']:.2f}", f"{s['quads']:.0f}", f"{s['seconds']:.1f}"]
        if "gain_singularity" in s:
            cells += [
                f"{s['gain_singularity']:+.1f} ({s['both']})",
                f"{s['gain_element_quality']:+.3f}",
            ]
        else:
            cells += ["", ""]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domains", type=Path, nargs="+", default=None, help="geometry files")
    ap.add_argument("--model", type=Path, default=None, help="learned policy (default: shipped)")
    ap.add_argument("--policies", nargs="+", default=list(BASELINE_POLICIES),
                    choices=BASELINE_POLICIES)  # fmt: skip
    ap.add_argument("--seed", type=int, default=0, help="the random policy's seed")
    ap.add_argument("--json", type=Path, default=None, help="write every figure here")
    args = ap.parse_args()
    paths = args.domains
    if paths is None:
        folder = shared_dir() / "benchmarks" / "paper_domains"
        paths = [folder / f"D{i}.json" for i in range(1, 11)]
        missing = [p for p in paths if not p.is_file()]
        if missing:
            sys.exit(f"skipped: the paper domains are not at {folder} (give --domains FILE ...)")
    learned = load_policy(args.model)
    policies = {"shipped" if args.model is None else "learned": learned}
    policies |= {name: baseline_policy(name, learned, args.seed) for name in args.policies}
    per_domain: dict = {}
    results: dict = {}
    for choose, cleanup in itertools.product(("best", "first"), (True, False)):
        reference = None
        for name, policy in policies.items():
            runs = [one(p, policy, choose, cleanup) for p in paths]
            per_domain[f"{name} {choose} cleanup={'on' if cleanup else 'off'}"] = runs
            results[(name, choose, cleanup)] = summarise(runs, reference)
            reference = runs if reference is None else reference
            s = results[(name, choose, cleanup)]
            took = sum(r.get("seconds", 0.0) for r in runs)
            line = f"{name:9s} choose={choose:5s} cleanup={cleanup!s:5s} finished"
            print(f"{line} {s['finished']}/{s['domains']} in {took:.0f} s", file=sys.stderr)
    ordered = dict(sorted(results.items(), key=lambda kv: list(policies).index(kv[0][0])))
    print(table(ordered))
    print(
        "\nMeans over the domains each row finished; gain = learned minus baseline (quality) "
        "or baseline minus learned (singularity), same choose/cleanup, over the (n) domains "
        "both finished: positive means learning helps."
    )
    if args.json:
        out = {
            "domains": [str(p) for p in paths],
            "rows": [
                {"policy": k[0], "choose": k[1], "cleanup": k[2], **v} for k, v in ordered.items()
            ],
            "per_domain": per_domain,
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2, default=float) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
