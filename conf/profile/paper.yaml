# @package _global_
# The paper's FreeMesh-S as the paper describes it (README, "The paper profile"): its MDP
# (point-only A2C, reward eq. 18 alone: no automatic closure, no snapping), samples for rules
# 0-2, eq. 21 over types 0-2, self-evolution that trains the same network on its own last
# meshing, four rounds, the last one evaluated; the mesher is the policy with a plain fallback
# and Laplacian smoothing, no ladder and no clean-up.
profile: paper
a2c:
  rule_head: false
  auto_close: false
  tolerances: {snap: 0.0}
extraction:
  rules: [0, 1, 2]
fnn:
  loss: paper
evolve:
  rounds: 4
  search: first
  samples: previous
  warm_start: true
  partial_meshes: true
  # The paper evolves on one domain (D2, one of its test domains); ours plays D2's part
  # (a bottleneck and sharp corners) so that D1-D10 stay unseen.
  domains: [domains/bottleneck.json]
  refine: [1]
  random_domains: 0
  max_elements: null
  teacher: mesher
  regular_only: false
mesher:
  fallback: plain
  # eq. 13's unit as the paper has it: the policy's points do not follow a size field.
  size_pull: 0.0
  valence_weight: 0.0
  optimize_below: 0.0
  front_size_weight: 0.0
  cleanup: false
  ladder: [{min_area_fraction: 0.1}]
evaluate:
  select_round: last
evolve_rounds:
  r1: {round: 1, prev: data/fnn}
  r2: {round: 2, prev: data/evolve/r1}
  r3: {round: 3, prev: data/evolve/r2}
  r4: {round: 4, prev: data/evolve/r3}
final_round: r4
