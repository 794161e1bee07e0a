# The defaults of freemesh.learn.a2c.A2CConfig, written by
# `python -m freemesh.pipeline.config --write-conf`: change them there, not here.
# Domains an episode is drawn from (the paper's training plate, Fig. 23a).
domains: [domains/pentagon.json]
# nodes of the shared hidden layer
hidden: 128
# learning rate, actor and critic alike (alpha = beta)
lr: 0.0001
# reward discount rate
gamma: 0.99
# standard deviation of both normal distributions (the start)
action_std: 1.0
# Learn a log standard deviation per coordinate (state-independent, from log(action_std)),
# as the authors' stable-baselines A2C does; off: fixed at action_std, as the paper says.
learn_std: false
# sampled coordinates are clipped to [-limit, limit]
action_limit: 1.5
# M of Algorithm 1
episodes: 1000
# T of Algorithm 1: steps (valid or not) per episode (patience: a cap)
max_steps: 200
# Invalid steps in a row that end an episode (the authors' env: 100); None: max_steps only.
patience: null
# Also learn the rule type (4 logits); without it the agent places a point only (rule 0).
rule_head: true
# The rules the rule head may choose (the others get probability 0); Fig. 11's: 0-2.
rules: [0, 1, 2, 3]
# Close four-vertex loops automatically (freemesh.learn.env); not in the paper's text.
auto_close: true
# Which: every valid four-loop, eq. 18 rewarded; last: the front's last, unrewarded (authors').
closure: every
# Added to the reward of the step that fills the domain (the authors' env: 10).
completion_reward: 0.0
# Validity thresholds of the environment's elements (snap 0: no snapping, as the paper).
tolerances:
  min_corner_deg: 2.0
  min_gap: 0.3
  snap: 0.4
  min_junction_deg: 20.0
  # Quad area at least this times ``L**2`` ...
  min_area_ratio: 0.05
  # ... and at least this (absolute, squared length units): no endless refinement of a wedge.
  min_area: 0.0
# network initialisation, action sampling and episode seeds
seed: 0
# the paper does not say which it used
optimizer: adam
# keep every episode's nodes/quads/qualities in its record
keep_meshes: true
