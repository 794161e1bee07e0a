"""Self-evolution (paper Fig. 22, step 2; Table 6): the FNN learns from its own meshes.

One round: the current policy meshes the evolution domains, experience extraction turns the
good elements of those meshes into samples, and the FNN is trained on them. Two ways, chosen by
:class:`EvolveConfig`:

* **FreeMesh's** (the default): the new samples join a growing sample set, capped at
  ``max_samples`` (a share ``a2c_share`` of the cap is kept for the A2C samples, the rest goes
  to the newest), a fresh network is trained on all of it, and meshing in a round uses the
  mesher's ``search`` mode ``"best"``: at every step the policy's prediction competes with the
  mesher's fallback candidates and the best by eq. 18 is kept, so the policy learns from meshes
  a little better than it makes by itself (policy improvement by search). Each round is
  validated on held-out domains (:func:`validate`: completion, then element quality times size
  fidelity, then how often the policy's own proposal was taken); the evaluation and the shipped
  policy take the round with the best score (``evaluate.select_round``).
* **The paper's** (``samples="previous"``, ``warm_start``, ``search="first"``,
  ``partial_meshes``): "the same FNN model will be trained using the extracted samples from
  the previous meshing result", the policy meshing by itself, and an unfinished mesh still a
  source of samples (the ``paper`` profile also ships the last round).

Samples keep their origin in the ``source`` column (``a2c:<episode>`` or
``r<round>:<domain>``), so every policy records how many of each it learned from.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import pandas as pd

from freemesh.errors import MeshingError
from freemesh.extraction.attempts import cleaned
from freemesh.extraction.mesher import MesherConfig, mesh_domain
from freemesh.extraction.policy import MLPPolicy
from freemesh.geom.domain import Domain, parse_domain
from freemesh.geom.generate import KINDS, random_domain, refine
from freemesh.geom.mesh import Mesh, boundary_node_mask, node_valence
from freemesh.geom.quality import element_quality
from freemesh.geom.sizefield import SizeField, pulled_unit
from freemesh.io.domain_files import load_domain
from freemesh.io.progress import progress
from freemesh.io.project_domains import EVOLUTION_DOMAINS, VALIDATION_DOMAINS
from freemesh.learn.experience import ExtractionConfig, extract_samples
from freemesh.learn.expert import choice_samples
from freemesh.learn.fnn import FNNConfig, sample_origins, train_fnn


@dataclass(frozen=True)
class EvolveConfig:
    rounds: int = 5  #: self-evolution rounds (Table 6 shows four)
    #: Mesher mode while evolving: "best" (search-improved) or "first" (the policy alone).
    search: Literal["best", "first"] = "best"
    #: "cumulative": train on all samples so far (capped); "evolved": on the evolution
    #: rounds' samples so far (capped), the A2C samples left out from round 1 on (expert
    #: iteration: the search's choices only); "previous": on the last round's only.
    samples: Literal["cumulative", "evolved", "previous"] = "evolved"
    max_samples: int = 400_000  #: cap on the cumulative sample set
    #: Share of the cap kept for A2C samples (the A2C -> FNN chain reaches the shipped policy).
    a2c_share: float = 0.25
    warm_start: bool = False  #: continue training the previous round's network
    partial_meshes: bool = False  #: learn from the quads of a domain the mesher did not finish
    #: The teacher the samples come from: "search", the cuts the mesher's search kept while
    #: meshing (:mod:`freemesh.learn.expert`: expert iteration, the policy learns to propose
    #: what the search chooses); "cleaned", experience extraction from the mesher's mesh after
    #: the topological clean-up and smoothing (``freemesh mesh``'s output); or "mesher",
    #: extraction from the mesh as the policy cut it (the paper's; before issue 9 ours:
    #: evolution tripled the policy's singularity).
    teacher: Literal["search", "mesher", "cleaned"] = "search"
    #: Learn only from the good elements whose interior nodes all have four neighbours: the
    #: policy is shown regular neighbourhoods only. False: every good element (the paper's).
    regular_only: bool = True
    domains: tuple[str, ...] = EVOLUTION_DOMAINS
    #: Each evolution domain is also meshed with its boundary segments split in this many parts:
    #: the same shapes with more layers of elements, so the policy carries over to any size.
    refine: tuple[int, ...] = (1, 2, 4)
    #: Seeded random domains (freemesh.geom.generate: stars, polyominoes, holes, spikes, necks,
    #: uneven spacing) meshed besides, and the seed they are drawn from.
    random_domains: int = 12
    random_seed: int = 0
    #: Good elements extracted from per round at most (teachers "cleaned" and "mesher"), a
    #: seeded choice over all its meshes (extraction costs per element; the sample cap keeps a
    #: few thousand anyway). None: all.
    max_elements: int | None = 3000
    validation_domains: tuple[str, ...] = VALIDATION_DOMAINS

    def __post_init__(self) -> None:
        if not 0.0 <= self.a2c_share <= 1.0:
            raise ValueError("a2c_share must lie in [0, 1]")
        if self.rounds < 0 or self.max_samples < 1:
            raise ValueError("rounds must be >= 0 and max_samples >= 1")


def evolution_domains(cfg: EvolveConfig) -> list[Domain]:
    """The domains a round meshes: ``cfg.domains`` at every ``cfg.refine`` factor, then
    ``cfg.random_domains`` random ones (kind ``i`` of :data:`freemesh.geom.generate.KINDS` in
    turn, seed ``random_seed * 1000 + i``)."""
    base = [load_domain(p) for p in cfg.domains]
    out = [refine(d, f) for f in cfg.refine for d in base]
    for i in range(cfg.random_domains):
        kind = KINDS[i % len(KINDS)]
        out.append(parse_domain(random_domain(kind, cfg.random_seed * 1000 + i)))
    return out


def validate(
    policy: MLPPolicy,
    domains: list[Domain],
    mesher: MesherConfig,
    reference_counts: list[int] | None = None,
) -> dict:
    """How a policy meshes held-out domains by itself: ``mesher`` as ``freemesh mesh
    --no-cleanup`` would use it.

    ``score`` orders policies: domains finished first; then, averaged over them, the element
    quality times the size fidelity ``min(r, 1/r)`` of the quad count against
    ``reference_counts`` (the element count a size-following mesher makes on the same boundary,
    Gmsh DelQuad in the pipeline; 1 without references) — a policy that lets elements grow
    towards the interior, or shrink, loses — times the share of interior nodes that are
    regular (:func:`regular_share`: singularity counts); then a quarter of the share of steps
    where the policy's own first proposal was taken.
    """
    refs = reference_counts or [0] * len(domains)
    done, first, steps, quality, fidelity, regular = 0, 0, 0, [], [], []
    for domain, ref in zip(domains, refs, strict=True):
        try:
            mesh = mesh_domain(domain, policy, mesher)
        except MeshingError:
            continue
        done += 1
        first += mesh.meta["first_choice"]
        steps += mesh.meta["steps"]
        quality.append(float(element_quality(mesh.quad_points()).mean()))
        ratio = len(mesh.quads) / ref if ref else 1.0
        fidelity.append(min(ratio, 1.0 / ratio))
        regular.append(regular_share(mesh))
    rate = first / max(steps, 1)
    mean_q = float(np.mean(quality)) if quality else 0.0
    mean_f = float(np.mean(fidelity)) if fidelity else 0.0
    shape = float(np.mean(np.multiply(quality, fidelity) * regular)) if quality else 0.0
    return {
        "val_domains_meshed": done,
        "val_domains": len(domains),
        "val_first_choice_rate": rate,
        "val_element_quality": mean_q,
        "val_size_fidelity": mean_f,
        "val_regular_share": float(np.mean(regular)) if regular else 0.0,
        "score": done + shape + 0.25 * rate,
    }


def cap_samples(samples: pd.DataFrame, cap: int, a2c_share: float, seed: int) -> pd.DataFrame:
    """At most ``cap`` samples: up to ``a2c_share * cap`` of the A2C samples (an evenly spread
    seeded subset when there are more), the rest the newest evolved ones, in their order."""
    if len(samples) <= cap:
        return samples
    from_a2c = samples["source"].astype(str).str.startswith("a2c:").to_numpy()
    a2c_rows = np.flatnonzero(from_a2c)
    keep_a2c = min(len(a2c_rows), round(a2c_share * cap))
    if keep_a2c < len(a2c_rows):
        rng = np.random.default_rng(seed)
        a2c_rows = np.sort(rng.choice(a2c_rows, size=keep_a2c, replace=False))
    evolved = np.flatnonzero(~from_a2c)
    evolved = evolved[len(evolved) - min(len(evolved), cap - keep_a2c) :]
    rows = np.sort(np.concatenate([a2c_rows, evolved]))
    return samples.iloc[rows].reset_index(drop=True)


def _chosen_elements(meshed: list, threshold: float, cfg: EvolveConfig, round_index: int):
    """Per mesh, the elements to extract from: all (None), or the good ones (regular ones with
    ``cfg.regular_only``), a seeded choice of at most ``cfg.max_elements`` of them over all
    meshes of the round."""
    good = [
        np.flatnonzero((q > threshold) & (regular_elements(m) if cfg.regular_only else True))
        for _, m, q in meshed
    ]
    total = sum(len(g) for g in good)
    if cfg.max_elements is None or total <= cfg.max_elements:
        return good if cfg.regular_only else [None] * len(meshed)
    rng = np.random.default_rng([cfg.random_seed, round_index])
    pick = np.sort(rng.choice(total, size=cfg.max_elements, replace=False))
    starts = np.cumsum([0] + [len(g) for g in good])
    bounds = zip(good, starts[:-1], starts[1:], strict=True)
    return [g[pick[(pick >= a) & (pick < b)] - a] for g, a, b in bounds]


def regular_share(mesh: Mesh) -> float:
    """The share of interior nodes with four neighbours (1 - singularity / interior nodes)."""
    n = len(mesh.nodes)
    interior = ~boundary_node_mask(n, mesh.quads, mesh.triangles)
    interior &= np.bincount(mesh.quads.reshape(-1), minlength=n) > 0
    if not interior.any():
        return 1.0
    return float(np.mean(node_valence(n, mesh.quads, mesh.triangles)[interior] == 4))


def regular_elements(mesh: Mesh) -> np.ndarray:
    """Per quad: whether every interior node of it has four neighbours (the singularity
    metric's regular); boundary nodes count as regular."""
    n = len(mesh.nodes)
    ok = (node_valence(n, mesh.quads, mesh.triangles) == 4) | boundary_node_mask(
        n, mesh.quads, mesh.triangles
    )
    return ok[mesh.quads].all(axis=1) if len(mesh.quads) else np.zeros(0, bool)


def _mesher_unit(domain: Domain, pull: float) -> Callable[[np.ndarray, float], float] | None:
    """The local unit the mesher read the policy's points in on ``domain`` (None: eq. 13's):
    the evolved samples' targets are expressed in it, or a policy trained on meshes made with
    the size pull would have the pull applied twice (measured: D1-D10 element quality 0.909
    with it applied again, 0.916 without)."""
    if not pull:
        return None
    field = SizeField.from_rings(domain.rings)
    return lambda p0, scale: pulled_unit(scale, field(p0[0], p0[1]), pull)


def evolve_round(
    policy: MLPPolicy,
    samples: pd.DataFrame,
    domains: list[Domain],
    round_index: int,
    cfg: EvolveConfig,
    extraction: ExtractionConfig,
    fnn: FNNConfig,
    mesher: MesherConfig,
    validation: list[Domain] = (),
    log: Callable[[dict], None] | None = None,
    reference_counts: list[int] | None = None,
) -> tuple[MLPPolicy, pd.DataFrame, dict]:
    """One round; returns the retrained policy, its training samples and the round's record.

    ``samples`` are the previous round's training samples (the A2C samples for round 1). With
    ``validation`` domains the record also holds :func:`validate`'s figures for the new policy
    (``reference_counts``: their reference element counts).
    """
    mesher_cfg = replace(mesher, choose=cfg.search)
    meshed = []
    total = valid = failed = 0
    new: list[pd.DataFrame] = []
    for domain in progress(domains, f"evolution round {round_index}", unit="domain"):
        choices: list | None = [] if cfg.teacher == "search" else None
        try:
            mesh = mesh_domain(domain, policy, mesher_cfg, choices=choices)
        except MeshingError as exc:
            failed += 1
            if not (cfg.partial_meshes and exc.partial is not None and len(exc.partial.quads)):
                continue
            mesh = exc.partial
        else:
            if cfg.teacher == "cleaned":
                mesh = cleaned(mesh, mesher_cfg.optimize_below)
        q = element_quality(mesh.quad_points())
        total += len(q)
        valid += int(np.count_nonzero(q > extraction.threshold))
        meshed.append((domain, mesh, q))
        if choices is not None:
            new.append(choice_samples(choices, f"r{round_index}:{domain.name}", extraction.rules))
    if cfg.teacher != "search":
        chosen = _chosen_elements(meshed, extraction.threshold, cfg, round_index)
        for (domain, mesh, q), only in zip(meshed, chosen, strict=True):
            source = f"r{round_index}:{domain.name}"
            unit = _mesher_unit(domain, mesher_cfg.size_pull)
            new.append(extract_samples(mesh.nodes, mesh.quads, extraction, source, q, only, unit))
    fresh = pd.concat(new, ignore_index=True) if new else samples.iloc[:0]
    if cfg.samples == "previous":
        # The paper trains on the last meshing's samples; with none, on what it had.
        grown = fresh if len(fresh) >= 2 else samples
    else:
        if cfg.samples == "evolved":
            samples = samples[~samples["source"].astype(str).str.startswith("a2c:").to_numpy()]
        grown = pd.concat([samples, fresh], ignore_index=True)
        grown = cap_samples(grown, cfg.max_samples, cfg.a2c_share, fnn.seed + round_index)
    fnn_cfg = replace(fnn, seed=fnn.seed + round_index)
    init = policy if cfg.warm_start else None
    new_policy, history = train_fnn(grown, fnn_cfg, init=init)
    record = {
        "round": round_index,
        "total_elements": total,
        "valid_elements": valid,
        "samples": len(fresh),
        "samples_total": len(grown),
        **sample_origins(grown),
        "failed_domains": failed,
        "val_loss": new_policy.meta["val_loss"],
        "val_type_accuracy": new_policy.meta["val_type_accuracy"],
        "val_point_rmse": new_policy.meta["val_point_rmse"],
        "epochs": len(history),
    }
    if validation:
        record |= validate(new_policy, list(validation), mesher, reference_counts)
    if log:
        log(record)
    return new_policy, grown, record
