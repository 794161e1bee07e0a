# @package _global_
# The whole pipeline in a few minutes on two cores: for CI and first contact.
profile: quick
a2c:
  episodes: 60
  max_steps: 120
extraction:
  max_episodes: 3
  min_elements: 10
  second_ring_draws: 0
fnn:
  hidden: [32, 16]
  max_epochs: 15
  patience: 4
evolve:
  rounds: 1
  domains: [domains/pentagon.json, domains/bottleneck.json]
  refine: [1, 2]
  random_domains: 2
  max_elements: 300
  validation_domains: [domains/val_kite.json]
evaluate:
  domains: [domains/val_kite.json]
  paper_domains: false
  baselines: [delquad]
  pictures: true  # one domain: six meshes (FreeMesh and Gmsh), a few seconds
  ablation: [constant, geometric, random]  # on its one domain: three meshings more
baselines:
  domains: [domains/pentagon.json]
evolve_rounds:
  r1: {round: 1, prev: data/fnn}
final_round: r1
