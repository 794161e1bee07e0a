"""Side-by-side evaluation: FreeMesh and the Gmsh baselines on the same domains.

Every method meshes every domain; each row holds the seven metrics of Table 4 (plus counts,
convexity and the worst scaled Jacobian), whether the mesh is all-quad, and the meshing speed
in elements per second (elements / ``meta.seconds``, loading and writing excluded; the median of
``repeats`` runs). FreeMesh takes the domain cleaned as CONTRACTS.md says (duplicates dropped,
odd boundaries split); the baselines take it as given, as the reference figures were made —
``gmsh_same_boundary`` adds DelQuad on FreeMesh's exact boundary too. With the mesher's
``cleanup`` (the default) ``freemesh`` is the cleaned-up mesh
(:mod:`freemesh.extraction.cleanup`, its time included) and ``freemesh-raw`` the same meshing
before the clean-up, so both come from one meshing per repeat.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd

from freemesh.assess.baselines import gmsh_quad_mesh, load_as_given
from freemesh.assess.fe_accuracy import poisson_errors
from freemesh.assess.metrics import QUALITY_KEYS, mesh_quality
from freemesh.errors import BaselineError, MeshingError
from freemesh.extraction.attempts import cleaned, mesh_until_done
from freemesh.extraction.baseline_policies import baseline_policy
from freemesh.extraction.mesher import MesherConfig
from freemesh.geom.generate import refine
from freemesh.geom.mesh import Mesh
from freemesh.io.domain_files import load_domain
from freemesh.io.progress import progress
from freemesh.io.project_domains import TEST_DOMAINS, VALIDATION_DOMAINS

#: Whether a higher value is better, per metric (stretch as Verdict defines it).
HIGHER_IS_BETTER = {
    "singularity": False,
    "element_quality": True,
    "min_angle_dev": False,
    "max_angle_dev": False,
    "scaled_jacobian": True,
    "stretch": True,
    "taper": False,
}
#: The seven metrics of Table 4, in the order the tables print them.
SEVEN = list(HIGHER_IS_BETTER)


@dataclass(frozen=True)
class EvalConfig:
    #: The project's held-out domains (never trained or evolved on): validation and test.
    domains: tuple[str, ...] = VALIDATION_DOMAINS + TEST_DOMAINS
    #: Add the paper's D1-D10 when ``../shared/benchmarks/paper_domains`` exists ...
    paper_domains: bool = True
    #: ... or only these of them, e.g. [D1, D2, D3] for Tables 7 and 8.
    paper_subset: tuple[str, ...] | None = None
    baselines: tuple[Literal["blossom", "delquad", "fullquad"], ...] = ("blossom", "delquad")
    #: Meshings per domain and method; the speed is their median.
    repeats: int = 1
    #: Also DelQuad on FreeMesh's own (cleaned) boundary.
    gmsh_same_boundary: bool = True
    pictures: bool = True  #: a PNG of every mesh, logged to MLflow
    #: Solve a Poisson problem on every all-quad mesh (:mod:`freemesh.assess.fe_accuracy`):
    #: the relative L2 and H1 errors per domain and method.
    fe_accuracy: bool = True
    #: The all-quad pair of the FE check at equal sizes: FreeMesh on the boundary split in two
    #: (``freemesh-x2``) beside Gmsh DelQuad subdivided to all quads (``gmsh-fullquad``), the
    #: same boundary nodes; DelQuad itself leaves triangles on some domains.
    fe_pair: bool = True
    #: Which evolution round is evaluated (and shipped): "best" by its validation score, or
    #: "last" (the paper's self-evolution ships its last round).
    select_round: Literal["best", "last"] = "best"
    #: The ablation: ``domains`` (the project's, not D1-D10) meshed also by each of these
    #: non-learned policies (:mod:`freemesh.extraction.baseline_policies`) with the same
    #: ``mesher`` settings, beside the evaluated policy; [] turns it off.
    ablation: tuple[Literal["constant", "geometric", "random"], ...] = (
        "constant",
        "geometric",
        "random",
    )
    #: The seed of the ablation's random policy.
    ablation_seed: int = 0


def evaluate_domains(
    paths: list[Path],
    policy,
    cfg: EvalConfig | None = None,
    mesher: MesherConfig | None = None,
    keep_meshes: bool = False,
) -> tuple[pd.DataFrame, dict[tuple[str, str], Mesh]]:
    """One row per (domain, method); the meshes too when ``keep_meshes``.

    With ``mesher.cleanup`` the ``freemesh`` row is the cleaned-up mesh and ``freemesh-raw``
    the same meshing before the clean-up. Where FreeMesh does not finish a domain, a
    ``freemesh-partial`` row measures the quads it made before it stopped (``coverage``: their
    share of the domain's area), so that a mesher that finishes nothing is still described.
    """
    cfg = cfg or EvalConfig()
    mesher = mesher or MesherConfig()
    raw_cfg = replace(mesher, cleanup=False)
    rows, meshes = [], {}
    for path in progress(paths, "evaluation", unit="domain"):

        def freemesh(p=path) -> list[Mesh]:
            raw = mesh_until_done(load_domain(p), policy, raw_cfg)
            return [cleaned(raw, mesher.optimize_below), raw] if mesher.cleanup else [raw]

        # (row names, one meshing giving a mesh per name, given the cleaned boundary?)
        methods = ("freemesh", "freemesh-raw") if mesher.cleanup else ("freemesh",)
        runs = [(methods, freemesh, True)]
        for m in cfg.baselines:
            runs.append(
                ((f"gmsh-{m}",), lambda p=path, m=m: [gmsh_quad_mesh(load_as_given(p), m)], False)
            )
        if cfg.fe_pair:
            runs.append(
                (
                    ("freemesh-x2",),
                    lambda p=path: [mesh_until_done(refine(load_domain(p), 2), policy, mesher)],
                    True,
                )
            )
            runs.append(
                (
                    ("gmsh-fullquad",),
                    lambda p=path: [gmsh_quad_mesh(load_as_given(p), "fullquad")],
                    False,
                )
            )
        if cfg.gmsh_same_boundary:
            runs.append(
                (
                    ("gmsh-delquad-same",),
                    lambda p=path: [gmsh_quad_mesh(load_domain(p), "delquad")],
                    True,
                )
            )
        for methods, run, cleaned_boundary in runs:
            try:
                # results[i][j]: repeat i, method j (one meshing can give several rows)
                results = [run() for _ in range(max(1, cfg.repeats))]
            except (MeshingError, BaselineError) as exc:
                rows += [
                    {"domain": Path(path).stem, "method": m, "ok": False, "error": str(exc)}
                    for m in methods
                ]
                partial = getattr(exc, "partial", None)
                if partial is not None and len(partial.quads):
                    name = f"{methods[0]}-partial"  # freemesh-partial, freemesh-x2-partial
                    rows.append(_row(Path(path), name, partial, np.nan, True))
                continue
            for j, method in enumerate(methods):
                mesh = results[0][j]
                seconds = statistics.median(r[j].meta["seconds"] for r in results)
                row = _row(Path(path), method, mesh, seconds, cleaned_boundary)
                rows.append(row | _fe_errors(mesh, cfg.fe_accuracy))
                if keep_meshes:
                    meshes[(Path(path).stem, method)] = mesh
    return pd.DataFrame(rows), meshes


def ablation_rows(
    paths: list[Path],
    like,
    names: tuple[str, ...],
    mesher: MesherConfig | None = None,
    seed: int = 0,
) -> pd.DataFrame:
    """One row per (domain, non-learned policy ``names``), as :func:`evaluate_domains` has its
    ``freemesh`` row: the same ladder and clean-up (``mesher``), the policies shaped like
    ``like`` (:func:`freemesh.extraction.baseline_policies.baseline_policy`); ``method`` is the
    policy's name, ``ok`` False (with the error) where it finished nothing."""
    mesher = mesher or MesherConfig()
    rows = []
    for name in names:
        policy = baseline_policy(name, like, seed)
        for path in progress(paths, f"ablation: {name}", unit="domain"):
            try:
                mesh = mesh_until_done(load_domain(path), policy, mesher)
            except MeshingError as exc:
                rows.append(
                    {"domain": Path(path).stem, "method": name, "ok": False, "error": str(exc)}
                )
                continue
            rows.append(_row(Path(path), name, mesh, mesh.meta["seconds"], True))
    return pd.DataFrame(rows, columns=None if rows else ["domain", "method", "ok", "error"])


def ablation(
    paths: list[Path],
    policy,
    rows: pd.DataFrame,
    names: tuple[str, ...],
    mesher: MesherConfig | None = None,
    seed: int = 0,
) -> dict[str, dict]:
    """The ablation of :func:`evaluate_domains`' ``rows``: ``paths`` meshed by each non-learned
    policy of ``names`` (:func:`ablation_rows`, shaped like ``policy``), and per policy its
    :func:`learning_gain` against the ``freemesh`` rows of the same domains."""
    base = ablation_rows(paths, policy, names, mesher, seed)
    stems = {Path(p).stem for p in paths}
    shipped = rows[(rows["method"] == "freemesh") & rows["domain"].isin(stems)]
    return {
        name: learning_gain(shipped, base[base["method"] == name] if len(base) else base)
        for name in names
    }


def learning_gain(shipped: pd.DataFrame, baseline: pd.DataFrame) -> dict:
    """The ablation of one non-learned policy: ``baseline``'s rows against ``shipped``'s (the
    evaluated policy's ``freemesh`` rows on the same domains).

    ``{"domains", "finished", "shipped_finished", "both", "mean", "shipped_mean", "gain"}``:
    the domains tried, finished by each, finished by both; the seven means of each over the
    domains both finished (None when there are none); and the learning gain per metric,
    shipped minus baseline for a metric where higher is better and baseline minus shipped where
    lower is, so that a positive gain always means the learned policy did better.
    """
    ok_b = baseline[baseline["ok"]].set_index("domain") if len(baseline) else pd.DataFrame()
    ok_s = shipped[shipped["ok"]].set_index("domain")
    both = sorted(set(ok_b.index) & set(ok_s.index))
    out = {
        "domains": int(baseline["domain"].nunique()) if len(baseline) else 0,
        "finished": len(ok_b),
        "shipped_finished": len(ok_s),
        "both": len(both),
        "mean": None,
        "shipped_mean": None,
        "gain": None,
    }
    if both:
        mb = {m: float(ok_b.loc[both, m].astype(float).mean()) for m in SEVEN}
        ms = {m: float(ok_s.loc[both, m].astype(float).mean()) for m in SEVEN}
        sign = {m: 1.0 if HIGHER_IS_BETTER[m] else -1.0 for m in SEVEN}
        out |= {
            "mean": mb,
            "shipped_mean": ms,
            "gain": {m: sign[m] * (ms[m] - mb[m]) + 0.0 for m in SEVEN},  # + 0.0: no -0.0
        }
    return out


def _row(path: Path, method: str, mesh: Mesh, seconds: float, cleaned_boundary: bool) -> dict:
    q = mesh_quality(mesh)
    return {
        "domain": path.stem,
        "method": method,
        "ok": True,
        "error": "",
        **{k: q[k] for k in QUALITY_KEYS},
        "all_quad": q["triangles"] == 0,
        "seconds": seconds,
        "elements_per_second": mesh.n_elements / seconds if seconds > 0 else np.inf,
        "boundary_nodes_kept": _boundary_kept(mesh, path, cleaned_boundary),
        "coverage": mesh.area() / load_domain(path).area,
        # FreeMesh only: the ladder's rung that finished, and how often the policy's own first
        # proposal was the quad cut (NaN for the baselines).
        "attempt": mesh.meta.get("attempt", np.nan),
        "first_choice_rate": (
            mesh.meta["first_choice"] / max(mesh.meta["steps"], 1)
            if "first_choice" in mesh.meta
            else np.nan
        ),
    }


def _fe_errors(mesh: Mesh, wanted: bool) -> dict:
    """The FE check's errors (NaN when not wanted or the mesh has triangles)."""
    if not wanted or len(mesh.triangles) or not len(mesh.quads):
        return {"fe_l2_error": np.nan, "fe_h1_error": np.nan, "fe_nodes": np.nan}
    fe = poisson_errors(mesh)
    return {"fe_l2_error": fe.l2_error, "fe_h1_error": fe.h1_error, "fe_nodes": fe.nodes}


def _boundary_kept(mesh: Mesh, path, cleaned_boundary: bool) -> bool:
    """Every boundary point the method was given is a node of the mesh, bit for bit.

    FreeMesh is given the cleaned boundary (CONTRACTS.md: coincident points dropped with a
    warning), the baselines the boundary as it stands in the file.
    """
    given = (load_domain(path) if cleaned_boundary else load_as_given(path)).boundary_points
    nodes = {tuple(p) for p in mesh.nodes.tolist()}
    return all(tuple(p) in nodes for p in given.tolist())


def averages(rows: pd.DataFrame) -> pd.DataFrame:
    """Per method: the mean of each metric over the domains it meshed, and counts."""
    ok = rows[rows["ok"]]
    cols = [*SEVEN, "quads", "triangles", "elements_per_second", "coverage"]
    agg = ok.groupby("method")[cols].mean()
    agg["domains_meshed"] = ok.groupby("method").size()
    agg["all_quad_domains"] = ok.groupby("method")["all_quad"].sum()
    agg["median_elements_per_second"] = ok.groupby("method")["elements_per_second"].median()
    return agg
