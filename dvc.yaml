# The pipeline. A skeleton for now: the learning stages (a2c_sampling, experience_extraction,
# fnn_train, evolve@rN, evaluate) arrive with the learning and pipeline issues.
stages:
  baselines:
    cmd: python -m freemesh.stages.baselines --out data/baselines
    deps:
      - src/freemesh/stages/baselines.py
      - src/freemesh/baselines.py
      - src/freemesh/metrics.py
      - domains
    params:
      - baselines
    outs:
      - data/baselines/meshes
      - data/baselines/per_domain.json
    metrics:
      - data/baselines/metrics.json:
          cache: false
