"""How long validating a huge outline takes: ``freemesh check`` on 100,000-point rings, the steps
of :func:`freemesh.geom.domain.parse_domain` one by one, and two regions noded along a shared
border (the hostile-input issue's targets).

Rings (``--points``, default 100,000), written to a temporary directory as point-list JSON:

* ``circle``: jittered angles on the unit circle (close points dropped as duplicates);
* ``wavy``:   the circle with 40 waves of 30 % amplitude;
* ``star``:   :mod:`freemesh.geom.generate`'s star kind, random radii in [0.3, 1]: every edge's
  bounding box overlaps thousands of others, the worst case for bounding-box methods (GEOS's
  own simplicity test takes about 15 s on it), the case the plane sweep of
  :mod:`freemesh.geom.ring_checks` is for.

Per ring: wall and CPU seconds of ``freemesh check`` in a fresh process (start-up, reading the
JSON and the summary included; the target is under 5 s in total), then, in this process, each
step of ``parse_domain`` (reading the points, dropping duplicates, recognising cut lines,
repeated points, the sweep for self-intersection, ``parse_domain`` as a whole). Then two squares
side by side whose shared side carries ``--border`` points of each, interleaved (every one a
T-junction): :func:`freemesh.geom.regions.conforming_regions`. CPU time is printed beside wall
time because a machine shared with other work stretches the wall time, not the CPU time.

    python benchmarks/boundary_checks.py [--points 100000] [--border 50000] [--seed 5]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from freemesh.geom import domain, ring_checks
from freemesh.geom.regions import conforming_regions

TARGET_SECONDS = 5.0


def rings(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = (np.arange(n) + rng.uniform(0.0, 0.9, n)) * (2 * np.pi / n)
    unit = np.c_[np.cos(t), np.sin(t)]
    return {
        "circle": unit * 10,
        "wavy": unit * (10 * (1 + 0.3 * np.sin(40 * t)))[:, None],
        "star": unit * (10 * rng.uniform(0.3, 1.0, n))[:, None],
    }


def timed(f, *args):
    wall, cpu = time.perf_counter(), time.process_time()
    out = f(*args)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def check_in_a_process(path: Path) -> tuple[float, float, int]:
    """Wall and CPU seconds (children's user + system) of ``freemesh check PATH``."""
    before = os.times()
    wall = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "freemesh.cli", "check", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - wall
    after = os.times()
    cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    return wall, cpu, proc.returncode


def two_regions(n: int) -> list:
    ys = np.linspace(0.0, 1.0, n + 1)
    a = [[0.0, 0.0]] + [[1.0, y] for y in ys[1:-1]] + [[1.0, 1.0], [0.0, 1.0]]
    mids = (ys[:-1] + ys[1:]) / 2
    b = [[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]] + [[1.0, y] for y in mids[::-1]]
    return [("A", [[np.array(a)]]), ("B", [[np.array(b)]])]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=100_000)
    parser.add_argument("--border", type=int, default=50_000)
    parser.add_argument("--seed", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print(f"freemesh check, {args.points:,}-point rings (target: under {TARGET_SECONDS} s)")
        print(f"{'ring':8s} {'wall s':>8s} {'cpu s':>8s} {'exit':>5s}  target")
        kinds = rings(args.points, args.seed)
        for name, ring in kinds.items():
            path = Path(tmp) / f"{name}.json"
            path.write_text(json.dumps(ring.tolist()))
            wall, cpu, code = check_in_a_process(path)
            verdict = "met" if wall < TARGET_SECONDS else f"missed (cpu {cpu:.1f} s)"
            print(f"{name:8s} {wall:8.2f} {cpu:8.2f} {code:5d}  {verdict}")
    print()
    print(f"parse_domain step by step ({args.points:,} points; wall / cpu seconds)")
    for name, ring in kinds.items():
        raw = ring.tolist()
        pts, *t_read = timed(domain._as_points, raw, "boundary")
        pts, *t_dup = timed(domain._drop_duplicates, pts, "boundary", [], 1e-5)
        _, *t_cut = timed(domain._split_cut_lines, pts, [])
        _, *t_rep = timed(domain._repeated_pairs, pts)
        _, *t_sweep = timed(ring_checks.self_crossing, pts)
        _, *t_all = timed(domain.parse_domain, raw)
        steps = {
            "read": t_read,
            "duplicates": t_dup,
            "cut lines": t_cut,
            "repeated": t_rep,
            "sweep": t_sweep,
            "parse_domain": t_all,
        }
        cells = "  ".join(f"{k} {w:.2f}/{c:.2f}" for k, (w, c) in steps.items())
        print(f"{name:8s} {cells}")
    print()
    _, wall, cpu = timed(conforming_regions, "two", two_regions(args.border))
    print(
        f"conforming_regions, two squares sharing a side of {args.border:,} + "
        f"{args.border - 1:,} interleaved points: wall {wall:.2f} s, cpu {cpu:.2f} s"
    )


if __name__ == "__main__":
    main()
