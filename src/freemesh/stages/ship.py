"""Copy a trained policy into the package (``src/freemesh/policy_data``) with its record.

Not a DVC stage (the shipped file is tracked by git, not DVC): run it after ``dvc repro``,

    python -m freemesh.stages.ship --from data/evolve/r3

and commit ``src/freemesh/policy_data/``. The record names the params, commit and file hash,
so that a test can check the shipped policy against it.
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import subprocess
from pathlib import Path

import yaml

from freemesh.policy import MLPPolicy, shipped_policy_path
from freemesh.stages.common import write_json


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--from", dest="source", type=Path, required=True)
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    args = ap.parse_args()
    src = args.source / "policy.npz"
    policy = MLPPolicy.load(src)  # refuse anything that is not a policy
    dest = shipped_policy_path()
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(src, dest)
    params = yaml.safe_load(args.params.read_text(encoding="utf-8"))
    commit = subprocess.run(
        ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=False
    ).stdout.strip()
    rounds = sorted(Path("data/evolve").glob("r*/metrics.json"))
    write_json(
        {
            "source": str(src),
            "sha256": hashlib.sha256(dest.read_bytes()).hexdigest(),
            "bytes": dest.stat().st_size,
            "commit": commit,
            "params": params,
            "fnn": {k: v for k, v in (policy.meta or {}).items() if k != "config"},
            "evolve_rounds": [yaml.safe_load(p.read_text()) for p in rounds],
        },
        dest.with_name("record.json"),
    )
    print(f"shipped {src} -> {dest} ({dest.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
