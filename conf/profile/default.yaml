# @package _global_
# The configuration that trains the shipped policy (20-40 minutes on two cores).
profile: default
evolve_rounds:
  r1: {round: 1, prev: data/fnn}
  r2: {round: 2, prev: data/evolve/r1}
  r3: {round: 3, prev: data/evolve/r2}
  r4: {round: 4, prev: data/evolve/r3}
  r5: {round: 5, prev: data/evolve/r4}
final_round: r5
