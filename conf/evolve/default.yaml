# The defaults of freemesh.learn.evolve.EvolveConfig, written by
# `python -m freemesh.pipeline.config --write-conf`: change them there, not here.
# self-evolution rounds (Table 6 shows four)
rounds: 5
# Mesher mode while evolving: "best" (search-improved) or "first" (the policy alone).
search: best
# "cumulative": train on all samples so far (capped); "evolved": on the evolution
# rounds' samples so far (capped), the A2C samples left out from round 1 on (expert
# iteration: the search's choices only); "previous": on the last round's only.
samples: evolved
# cap on the cumulative sample set
max_samples: 400000
# Share of the cap kept for A2C samples (the A2C -> FNN chain reaches the shipped policy).
a2c_share: 0.25
# continue training the previous round's network
warm_start: false
# learn from the quads of a domain the mesher did not finish
partial_meshes: false
# The teacher the samples come from: "search", the cuts the mesher's search kept while
# meshing (:mod:`freemesh.learn.expert`: expert iteration, the policy learns to propose
# what the search chooses); "cleaned", experience extraction from the mesher's mesh after
# the topological clean-up and smoothing (``freemesh mesh``'s output); or "mesher",
# extraction from the mesh as the policy cut it (the paper's; before issue 9 ours:
# evolution tripled the policy's singularity).
teacher: search
# Learn only from the good elements whose interior nodes all have four neighbours: the
# policy is shown regular neighbourhoods only. False: every good element (the paper's).
regular_only: true
domains:
- domains/pentagon.json
- domains/bracket.json
- domains/bottleneck.json
- domains/wedge.json
- domains/uneven.json
- domains/plate_hole.json
- domains/gear.json
- domains/triangle_sharp.json
- domains/two_holes.json
- domains/comb.json
- domains/blob.json
- domains/annulus.json
# Each evolution domain is also meshed with its boundary segments split in this many parts:
# the same shapes with more layers of elements, so the policy carries over to any size.
refine: [1, 2, 4]
# Seeded random domains (freemesh.geom.generate: stars, polyominoes, holes, spikes, necks,
# uneven spacing) meshed besides, and the seed they are drawn from.
random_domains: 12
random_seed: 0
# Good elements extracted from per round at most (teachers "cleaned" and "mesher"), a
# seeded choice over all its meshes (extraction costs per element; the sample cap keeps a
# few thousand anyway). None: all.
max_elements: 3000
validation_domains:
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
