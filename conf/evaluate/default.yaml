# The defaults of freemesh.assess.evaluation.EvalConfig, written by
# `python -m freemesh.pipeline.config --write-conf`: change them there, not here.
# The project's held-out domains (never trained or evolved on): validation and test.
domains:
- domains/val_blob.json
- domains/val_kite.json
- domains/val_lshape_fine.json
- domains/val_trapezoid.json
- domains/val_channel.json
- domains/val_gear12.json
- domains/val_plate_holes.json
- domains/val_graded.json
- domains/val_wedge_sharp.json
- domains/val_strip.json
- domains/val_blob_large.json
- domains/val_bracket_holes.json
- domains/val_cross.json
- domains/val_annulus_fine.json
- domains/test_gear_fine.json
- domains/test_manifold.json
- domains/test_serpentine.json
- domains/test_graded_l.json
- domains/test_clustered_hex.json
- domains/test_needle_wedge.json
- domains/test_thin_strip.json
- domains/test_curved_strip.json
- domains/test_keyhole.json
- domains/test_star_holes.json
- domains/test_tee.json
- domains/test_notched_plate.json
# Add the paper's D1-D10 when ``../shared/benchmarks/paper_domains`` exists ...
paper_domains: true
# ... or only these of them, e.g. [D1, D2, D3] for Tables 7 and 8.
paper_subset: null
baselines: [blossom, delquad]
# Meshings per domain and method; the speed is their median.
repeats: 1
# Also DelQuad on FreeMesh's own (cleaned) boundary.
gmsh_same_boundary: true
# a PNG of every mesh, logged to MLflow
pictures: true
# Solve a Poisson problem on every all-quad mesh (:mod:`freemesh.assess.fe_accuracy`):
# the relative L2 and H1 errors per domain and method.
fe_accuracy: true
# The all-quad pair of the FE check at equal sizes: FreeMesh on the boundary split in two
# (``freemesh-x2``) beside Gmsh DelQuad subdivided to all quads (``gmsh-fullquad``), the
# same boundary nodes; DelQuad itself leaves triangles on some domains.
fe_pair: true
# Which evolution round is evaluated (and shipped): "best" by its validation score, or
# "last" (the paper's self-evolution ships its last round).
select_round: best
# The ablation: ``domains`` (the project's, not D1-D10) meshed also by each of these
# non-learned policies (:mod:`freemesh.extraction.baseline_policies`) with the same
# ``mesher`` settings, beside the evaluated policy; [] turns it off.
ablation: [constant, geometric, random]
# The seed of the ablation's random policy.
ablation_seed: 0
