# @package _global_
# The paper's FreeMesh-S as the paper describes it (README, "The paper profile"), following the
# authors' public code where the two differ (docs/paper.md): its MDP (an A2C actor over rules
# 0-2 of Fig. 2, Fig. 11, with a learnt log sigma starting at 0 as the authors' stable-baselines
# A2C; an episode ends after 100 invalid steps in a row, the authors' T; the last four-vertex
# loop is closed by itself and the domain's completion earns +10, as in the authors'
# environment; reward eq. 18 otherwise, no snapping), samples for rules 0-2, eq. 21 over types
# 0-2, self-evolution that trains the same network on its own last meshing, four rounds, the
# last one evaluated; the mesher is the policy with a plain fallback and Laplacian smoothing,
# no ladder and no clean-up.
profile: paper
a2c:
  rule_head: true
  rules: [0, 1, 2]
  learn_std: true
  patience: 100
  # a hard cap only: an episode ends by patience (or a full domain) long before it
  max_steps: 1000
  auto_close: true
  closure: last
  completion_reward: 10.0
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
