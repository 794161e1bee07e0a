# Composed from conf/ by `python -m freemesh.pipeline.config` (as `dvc exp run` does).
a2c:
  domains:
  - domains/pentagon.json
  hidden: 128
  lr: 0.0001
  gamma: 0.99
  action_std: 1.0
  learn_std: false
  action_limit: 1.5
  episodes: 1000
  max_steps: 200
  patience: null
  rule_head: true
  rules:
  - 0
  - 1
  - 2
  - 3
  auto_close: true
  closure: every
  completion_reward: 0.0
  tolerances:
    min_corner_deg: 2.0
    min_gap: 0.3
    snap: 0.4
    min_junction_deg: 20.0
    min_area_ratio: 0.05
    min_area: 0.0
  seed: 0
  optimizer: adam
  keep_meshes: true
extraction:
  threshold: 0.7
  min_elements: 20
  max_neighbours: 8
  second_ring_draws: 2
  deduplicate: true
  fan_radius: 3.0
  rules:
  - 0
  - 1
  - 2
  - 3
  max_episodes: 40
  seed: 0
fnn:
  hidden:
  - 64
  - 128
  - 64
  - 32
  - 16
  loss: classify
  lr: 0.001
  batch_size: 512
  max_epochs: 100
  patience: 12
  val_fraction: 0.15
  point_weight: 1.0
  seed: 0
  threads: 2
evolve:
  rounds: 5
  search: best
  samples: evolved
  max_samples: 400000
  a2c_share: 0.25
  warm_start: false
  partial_meshes: false
  teacher: search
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
  refine:
  - 1
  - 2
  - 4
  random_domains: 12
  random_seed: 0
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
mesher:
  tolerances:
    min_corner_deg: 2.0
    min_gap: 0.3
    snap: 0.4
    min_junction_deg: 20.0
    min_area_ratio: 0.05
    min_area: 0.0
  fallback: full
  quality_floor: 0.5
  vertices_per_step: 6
  smallest_loop_first: false
  rings:
  - 0.15
  - 0.35
  - 0.6
  ring_points: 8
  best_rings:
  - 0.2
  size_weight: 0.5
  front_size_weight: 1.0
  valence_weight: 0.2
  steps_per_quad: 15
  max_steps_extra: 1000
  choose: best
  checks_per_quad: 60
  checks_extra: 20000
  small_loop_budget: 0
  max_absorbs: 40
  max_backtracks: 40
  search_vertices: 30
  quadrangulate_below: 0
  size_pull: 0.5
  smoothing: laplacian
  smoothing_iterations: 30
  optimize_below: 0.5
  ladder:
  - min_area_fraction: 0.3
    smallest_loop_first: false
  - min_area_fraction: 0.3
    smallest_loop_first: true
  - min_area_fraction: 0.1
    smallest_loop_first: false
  - min_area_fraction: 0.1
    smallest_loop_first: true
  - min_area_fraction: 0.5
    smallest_loop_first: false
  cleanup: true
evaluate:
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
  paper_domains: true
  paper_subset: null
  baselines:
  - blossom
  - delquad
  repeats: 1
  gmsh_same_boundary: true
  pictures: true
  fe_accuracy: true
  fe_pair: true
  select_round: best
  ablation:
  - constant
  - geometric
  - random
  ablation_seed: 0
baselines:
  methods:
  - blossom
  - delquad
  domains:
  - domains/pentagon.json
  - domains/bracket.json
  - domains/bottleneck.json
  - domains/wedge.json
  - domains/uneven.json
  - domains/plate_hole.json
  seed: 0
profile: default
evolve_rounds:
  r1:
    round: 1
    prev: data/fnn
  r2:
    round: 2
    prev: data/evolve/r1
  r3:
    round: 3
    prev: data/evolve/r2
  r4:
    round: 4
    prev: data/evolve/r3
  r5:
    round: 5
    prev: data/evolve/r4
final_round: r5
