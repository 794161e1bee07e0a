# @package _global_
# The paper's settings where they differ from the default: the A2C agent places a point only
# (rule 0), the FNN loss is eq. 21 with the type regressed, four self-evolution rounds
# (Table 6) meshed by the policy alone.
profile: paper
a2c:
  rule_head: false
fnn:
  loss: paper
evolve:
  rounds: 4
  search: first
evolve_rounds:
  r1: {round: 1, prev: data/fnn}
  r2: {round: 2, prev: data/evolve/r1}
  r3: {round: 3, prev: data/evolve/r2}
  r4: {round: 4, prev: data/evolve/r3}
final_round: r4
