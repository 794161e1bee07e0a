"""Meshing that finishes: one domain tried with a fixed ladder of mesher settings in turn.

One pass of :func:`freemesh.extraction.mesher.mesh_domain` can run out of work on a hard
domain, mostly where fronts meet in a narrow part and the quads made there get ever smaller
until no valid one is left. A larger floor on the quad area stops that early, at the price of
failing where a small quad was the only way; fronts handled smallest loop first get round other
dead ends. The ladder (``MesherConfig.ladder``, default
:data:`freemesh.extraction.mesher.LADDER`) was measured on the paper's D1-D10 and the project's
domains with the shipped policy: no single rung meshes all of them, the ladder does. It is
deterministic: the same domain, policy and settings give the same rung and the same mesh.

``freemesh mesh``, the evaluation and the benchmarks use this; self-evolution meshes with one
pass (a domain it cannot finish is only a domain with fewer samples). The mesh that finishes is
then cleaned up (:mod:`freemesh.extraction.cleanup`: fewer irregular nodes, better shapes)
when ``MesherConfig.cleanup`` is on; self-evolution learns from the policy's own elements,
before any clean-up.
"""

from __future__ import annotations

import time
from dataclasses import replace

from freemesh.errors import MeshingError
from freemesh.extraction.cleanup import clean_up
from freemesh.extraction.mesher import MesherConfig, Rung, mesh_domain
from freemesh.extraction.policy import Policy
from freemesh.geom.domain import Domain
from freemesh.geom.mesh import Mesh


def rung_config(domain: Domain, rung: Rung, base: MesherConfig) -> MesherConfig:
    floor = (rung.min_area_fraction * float(domain.segment_lengths().min())) ** 2
    return replace(
        base,
        tolerances=replace(base.tolerances, min_area=floor),
        smallest_loop_first=rung.smallest_loop_first,
    )


def mesh_until_done(
    domain: Domain, policy: Policy, config: MesherConfig | None = None, seed: int = 0
) -> Mesh:
    """The first rung's mesh that finishes, cleaned up when ``config.cleanup``; ``meta`` says
    which rung, and ``seconds`` counts every rung tried and the clean-up.

    Raises :class:`MeshingError` naming every rung's reason when none finishes, with the last
    rung's partial mesh.
    """
    cfg = config or MesherConfig()
    t0 = time.perf_counter()
    reasons = []
    partial = None
    for k, rung in enumerate(cfg.ladder):
        try:
            mesh = mesh_domain(domain, policy, rung_config(domain, rung, cfg), seed=seed)
        except MeshingError as exc:
            reasons.append(f"attempt {k + 1}: {exc}")
            partial = exc.partial
            continue
        meta = {
            **mesh.meta,
            "attempt": k + 1,
            "attempts": len(cfg.ladder),
            "seconds": time.perf_counter() - t0,
            "seconds_last_attempt": mesh.meta["seconds"],
        }
        mesh = replace(mesh, meta=meta)
        return cleaned(mesh, cfg.optimize_below) if cfg.cleanup else mesh
    raise MeshingError(
        f"no attempt of {len(cfg.ladder)} finished; " + "; ".join(reasons), partial=partial
    )


def cleaned(mesh: Mesh, optimize_below: float = 0.0) -> Mesh:
    """:func:`freemesh.extraction.cleanup.clean_up` (its smoothing followed by the optimisation
    of the quads below ``optimize_below``), its time added to ``meta["seconds"]``."""
    out = clean_up(mesh, optimize_below=optimize_below)
    if "cleanup" not in out.meta:  # not an all-quad mesh: left as it was
        return out
    return out.with_meta(seconds=mesh.meta.get("seconds", 0.0) + out.meta["cleanup"]["seconds"])
