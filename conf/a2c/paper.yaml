# Algorithm 1 with the paper's settings (Experiment 1); the rule head is FreeMesh's addition
# (the paper's agent places a point only, rule 0), measured to help: see README.
domains: [domains/pentagon.json]
episodes: 1000
max_steps: 200
rule_head: true
hidden: 128
lr: 0.0001
gamma: 0.99
action_std: 1.0
action_limit: 1.5
optimizer: adam
keep_meshes: true
seed: 0
