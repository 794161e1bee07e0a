# The FreeMesh-S pipeline: A2C sampling -> experience extraction -> FNN -> self-evolution rounds.
# params.yaml (composed from conf/ by `dvc exp run`, or as committed for `dvc repro`) provides
# evolve_rounds (round -> predecessor folder) and final_round.
plots:
  # Fig. 25: elements per episode with eta_e above 0, 0.3, 0.5 and 0.7 during A2C training.
  - fig25_a2c_elements:
      x: episode
      y:
        data/a2c/curve.csv: [elements_q0, elements_q03, elements_q05, elements_q07]
  # Table 6: total and valid elements meshed, and samples, per self-evolution round.
  - table6_rounds:
      x: round
      y:
        data/eval/rounds.csv: [total_elements, valid_elements, samples]
stages:
  a2c_sampling:
    cmd: python -m freemesh.stages.a2c_sampling --out data/a2c
    deps:
      - src/freemesh/stages/a2c_sampling.py
      - src/freemesh/stages/common.py
      - src/freemesh/config.py
      - src/freemesh/a2c.py
      - src/freemesh/env.py
      - src/freemesh/rules.py
      - src/freemesh/front.py
      - src/freemesh/state.py
      - domains/pentagon.json
    params:
      - a2c
    outs:
      - data/a2c/episodes.npz
      - data/a2c/model.pt
    metrics:
      - data/a2c/metrics.json:
          cache: false
    plots:
      - data/a2c/curve.csv:
          cache: false
  experience_extraction:
    cmd: python -m freemesh.stages.experience_extraction --episodes data/a2c/episodes.npz --out data/samples
    deps:
      - src/freemesh/stages/experience_extraction.py
      - src/freemesh/experience.py
      - data/a2c/episodes.npz
    params:
      - extraction
    outs:
      - data/samples/samples.parquet
      - data/samples/episodes.csv
    metrics:
      - data/samples/metrics.json:
          cache: false
  fnn_train:
    cmd: python -m freemesh.stages.fnn_train --samples data/samples/samples.parquet --out data/fnn
    deps:
      - src/freemesh/stages/fnn_train.py
      - src/freemesh/fnn.py
      - data/samples/samples.parquet
    params:
      - fnn
    outs:
      - data/fnn/policy.npz
      - data/fnn/history.csv
    metrics:
      - data/fnn/metrics.json:
          cache: false
  evolve:
    foreach: ${evolve_rounds}
    do:
      cmd: >-
        python -m freemesh.stages.evolve --round ${item.round} --prev ${item.prev}
        --samples data/samples/samples.parquet --out data/evolve/${key}
      deps:
        - src/freemesh/stages/evolve.py
        - src/freemesh/evolve.py
        - src/freemesh/mesher.py
        - src/freemesh/experience.py
        - src/freemesh/fnn.py
        - ${item.prev}/policy.npz
        - data/samples/samples.parquet
        - domains
      params:
        - evolve
        - extraction
        - fnn
      outs:
        - data/evolve/${key}/policy.npz
        - data/evolve/${key}/samples.parquet
      metrics:
        - data/evolve/${key}/metrics.json:
            cache: false
  evaluate:
    cmd: python -m freemesh.stages.evaluate --evolve data/evolve --out data/eval
    deps:
      - src/freemesh/stages/evaluate.py
      - src/freemesh/evaluation.py
      - src/freemesh/report.py
      - src/freemesh/mesher.py
      - src/freemesh/attempts.py
      - src/freemesh/cleanup.py
      - src/freemesh/smoothing.py
      - src/freemesh/baselines.py
      - src/freemesh/metrics.py
      - data/evolve/${final_round}/policy.npz
    params:
      - evaluate
      - final_round
    outs:
      - data/eval/rows.csv
      - data/eval/report.md:
          cache: false
    metrics:
      - data/eval/metrics.json:
          cache: false
    plots:
      - data/eval/rounds.csv:
          cache: false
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
