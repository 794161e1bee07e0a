# The FreeMesh-S pipeline: A2C sampling -> experience extraction -> FNN -> self-evolution rounds.
# Every stage's src/ deps are the modules its entry module imports, written by
# `python -m freemesh.pipeline.deps --write` (a test checks them).
# params.yaml (composed from conf/ by `dvc exp run`, or as committed for `dvc repro`) provides
# evolve_rounds (round -> predecessor folder) and final_round.
#
# Outputs: each stage's metrics.json (its few headline figures, freemesh.pipeline.headline) is
# `cache: false`, committed to git with dvc.lock, so that every experiment's commit holds it
# (`dvc exp show` and `dvc exp diff` read it there). Every other output is DVC-cached and
# listed in the .gitignore of its folder, the summary.json beside each metrics.json (the rest
# of the stage's figures) and the plots' tables included: a plain output with `cache: false`
# would keep its stage out of DVC's run cache, which restores a stage already run with the
# same code, data and parameters instead of running it again (the A2C of a second quick
# experiment, or of `dvc exp run --temp`).
#
# The only plots are these two; the tables they read are plain outputs. `dvc plots show`
# writes dvc_plots/index.html, which loads Vega from a CDN (a browser online draws it);
# `freemesh plots -o DIR` draws the same figures offline (matplotlib PNGs).
plots:
  # Fig. 25: elements per episode with eta_e above 0, 0.3, 0.5 and 0.7 during A2C training.
  - fig25_a2c_elements:
      title: "Fig. 25: elements per A2C episode above four quality levels"
      template: linear
      x: episode
      x_label: A2C episode
      y:
        data/a2c/curve.csv: [elements_q0, elements_q03, elements_q05, elements_q07]
      y_label: elements per episode
  # Table 6: total and valid elements meshed, and samples, per self-evolution round.
  - table6_rounds:
      title: "Table 6: elements meshed, valid elements and samples per self-evolution round"
      template: linear
      x: round
      x_label: self-evolution round
      y:
        data/eval/rounds.csv: [total_elements, valid_elements, samples]
      y_label: count
stages:
  a2c_sampling:
    cmd: python -m freemesh.pipeline.stages.a2c_sampling --out data/a2c
    deps:
      - src/freemesh/errors.py
      - src/freemesh/extraction/closures.py
      - src/freemesh/extraction/fan.py
      - src/freemesh/extraction/front.py
      - src/freemesh/extraction/kernels.py
      - src/freemesh/extraction/quadrangulate.py
      - src/freemesh/extraction/rules.py
      - src/freemesh/extraction/state.py
      - src/freemesh/extraction/validity_kernels.py
      - src/freemesh/geom/compiled.py
      - src/freemesh/geom/domain.py
      - src/freemesh/geom/mesh.py
      - src/freemesh/geom/planar.py
      - src/freemesh/geom/quality.py
      - src/freemesh/geom/ring_checks.py
      - src/freemesh/io/domain_files.py
      - src/freemesh/io/episodes.py
      - src/freemesh/io/files.py
      - src/freemesh/io/places.py
      - src/freemesh/io/progress.py
      - src/freemesh/io/project_domains.py
      - src/freemesh/learn/a2c.py
      - src/freemesh/learn/dense.py
      - src/freemesh/learn/env.py
      - src/freemesh/pipeline/config.py
      - src/freemesh/pipeline/headline.py
      - src/freemesh/pipeline/stages/a2c_sampling.py
      - src/freemesh/pipeline/stages/common.py
      - domains
    params:
      - a2c
    outs:
      - data/a2c/episodes.npz
      - data/a2c/model.pt
      - data/a2c/curve.csv
      - data/a2c/summary.json
    metrics:
      - data/a2c/metrics.json:
          cache: false
  experience_extraction:
    cmd: python -m freemesh.pipeline.stages.experience_extraction --episodes data/a2c/episodes.npz --out data/samples
    deps:
      - src/freemesh/errors.py
      - src/freemesh/extraction/fan.py
      - src/freemesh/extraction/front.py
      - src/freemesh/extraction/kernels.py
      - src/freemesh/extraction/rules.py
      - src/freemesh/extraction/state.py
      - src/freemesh/extraction/validity_kernels.py
      - src/freemesh/geom/compiled.py
      - src/freemesh/geom/domain.py
      - src/freemesh/geom/planar.py
      - src/freemesh/geom/quality.py
      - src/freemesh/geom/ring_checks.py
      - src/freemesh/io/episodes.py
      - src/freemesh/io/files.py
      - src/freemesh/io/places.py
      - src/freemesh/learn/experience.py
      - src/freemesh/pipeline/config.py
      - src/freemesh/pipeline/headline.py
      - src/freemesh/pipeline/stages/common.py
      - src/freemesh/pipeline/stages/experience_extraction.py
      - data/a2c/episodes.npz
    params:
      - extraction
    outs:
      - data/samples/samples.parquet
      - data/samples/episodes.csv
      - data/samples/summary.json
    metrics:
      - data/samples/metrics.json:
          cache: false
  fnn_train:
    cmd: python -m freemesh.pipeline.stages.fnn_train --samples data/samples/samples.parquet --out data/fnn
    deps:
      - src/freemesh/errors.py
      - src/freemesh/extraction/fan.py
      - src/freemesh/extraction/front.py
      - src/freemesh/extraction/kernels.py
      - src/freemesh/extraction/policy.py
      - src/freemesh/extraction/rules.py
      - src/freemesh/extraction/state.py
      - src/freemesh/extraction/validity_kernels.py
      - src/freemesh/geom/compiled.py
      - src/freemesh/geom/domain.py
      - src/freemesh/geom/planar.py
      - src/freemesh/geom/quality.py
      - src/freemesh/geom/ring_checks.py
      - src/freemesh/io/files.py
      - src/freemesh/io/places.py
      - src/freemesh/io/policy_files.py
      - src/freemesh/io/progress.py
      - src/freemesh/learn/dense.py
      - src/freemesh/learn/fnn.py
      - src/freemesh/pipeline/config.py
      - src/freemesh/pipeline/headline.py
      - src/freemesh/pipeline/stages/common.py
      - src/freemesh/pipeline/stages/fnn_train.py
      - data/samples/samples.parquet
    params:
      - fnn
    outs:
      - data/fnn/policy.npz
      - data/fnn/history.csv
      - data/fnn/summary.json
    metrics:
      - data/fnn/metrics.json:
          cache: false
  evolve:
    foreach: ${evolve_rounds}
    do:
      cmd: >-
        python -m freemesh.pipeline.stages.evolve --round ${item.round} --prev ${item.prev}
        --samples data/samples/samples.parquet --out data/evolve/${key}
      deps:
        - src/freemesh/assess/baselines.py
        - src/freemesh/errors.py
        - src/freemesh/extraction/attempts.py
        - src/freemesh/extraction/candidate_kernels.py
        - src/freemesh/extraction/choices.py
        - src/freemesh/extraction/cleanup.py
        - src/freemesh/extraction/cleanup_kernels.py
        - src/freemesh/extraction/cleanup_search.py
        - src/freemesh/extraction/closures.py
        - src/freemesh/extraction/dead_ends.py
        - src/freemesh/extraction/fan.py
        - src/freemesh/extraction/front.py
        - src/freemesh/extraction/kernels.py
        - src/freemesh/extraction/mesher.py
        - src/freemesh/extraction/policy.py
        - src/freemesh/extraction/quadrangulate.py
        - src/freemesh/extraction/rules.py
        - src/freemesh/extraction/smoothing.py
        - src/freemesh/extraction/state.py
        - src/freemesh/extraction/step_kernels.py
        - src/freemesh/extraction/step_loop.py
        - src/freemesh/extraction/step_state.py
        - src/freemesh/extraction/validity_kernels.py
        - src/freemesh/extraction/vertex_search.py
        - src/freemesh/extraction/worst_quads.py
        - src/freemesh/geom/compiled.py
        - src/freemesh/geom/discretise.py
        - src/freemesh/geom/domain.py
        - src/freemesh/geom/generate.py
        - src/freemesh/geom/local_size.py
        - src/freemesh/geom/mesh.py
        - src/freemesh/geom/planar.py
        - src/freemesh/geom/quality.py
        - src/freemesh/geom/regions.py
        - src/freemesh/geom/resample.py
        - src/freemesh/geom/ring_checks.py
        - src/freemesh/geom/sizefield.py
        - src/freemesh/io/domain_files.py
        - src/freemesh/io/files.py
        - src/freemesh/io/gmsh_lock.py
        - src/freemesh/io/places.py
        - src/freemesh/io/policy_files.py
        - src/freemesh/io/progress.py
        - src/freemesh/io/project_domains.py
        - src/freemesh/learn/dense.py
        - src/freemesh/learn/evolve.py
        - src/freemesh/learn/experience.py
        - src/freemesh/learn/expert.py
        - src/freemesh/learn/fnn.py
        - src/freemesh/pipeline/config.py
        - src/freemesh/pipeline/headline.py
        - src/freemesh/pipeline/stages/common.py
        - src/freemesh/pipeline/stages/evolve.py
        - ${item.prev}/policy.npz
        - data/samples/samples.parquet
        - domains
      params:
        - evolve
        - extraction
        - fnn
        - mesher
      outs:
        - data/evolve/${key}/policy.npz
        - data/evolve/${key}/samples.parquet
        - data/evolve/${key}/summary.json
      metrics:
        - data/evolve/${key}/metrics.json:
            cache: false
  evaluate:
    cmd: python -m freemesh.pipeline.stages.evaluate --evolve data/evolve --out data/eval
    deps:
      - src/freemesh/assess/baselines.py
      - src/freemesh/assess/evaluation.py
      - src/freemesh/assess/fe_accuracy.py
      - src/freemesh/assess/metrics.py
      - src/freemesh/assess/plot.py
      - src/freemesh/assess/report.py
      - src/freemesh/errors.py
      - src/freemesh/extraction/attempts.py
      - src/freemesh/extraction/baseline_policies.py
      - src/freemesh/extraction/candidate_kernels.py
      - src/freemesh/extraction/choices.py
      - src/freemesh/extraction/cleanup.py
      - src/freemesh/extraction/cleanup_kernels.py
      - src/freemesh/extraction/cleanup_search.py
      - src/freemesh/extraction/closures.py
      - src/freemesh/extraction/dead_ends.py
      - src/freemesh/extraction/fan.py
      - src/freemesh/extraction/front.py
      - src/freemesh/extraction/kernels.py
      - src/freemesh/extraction/mesher.py
      - src/freemesh/extraction/policy.py
      - src/freemesh/extraction/quadrangulate.py
      - src/freemesh/extraction/rules.py
      - src/freemesh/extraction/smoothing.py
      - src/freemesh/extraction/state.py
      - src/freemesh/extraction/step_kernels.py
      - src/freemesh/extraction/step_loop.py
      - src/freemesh/extraction/step_state.py
      - src/freemesh/extraction/validity_kernels.py
      - src/freemesh/extraction/vertex_search.py
      - src/freemesh/extraction/worst_quads.py
      - src/freemesh/geom/compiled.py
      - src/freemesh/geom/discretise.py
      - src/freemesh/geom/domain.py
      - src/freemesh/geom/generate.py
      - src/freemesh/geom/local_size.py
      - src/freemesh/geom/mesh.py
      - src/freemesh/geom/planar.py
      - src/freemesh/geom/quality.py
      - src/freemesh/geom/regions.py
      - src/freemesh/geom/resample.py
      - src/freemesh/geom/ring_checks.py
      - src/freemesh/geom/sizefield.py
      - src/freemesh/io/domain_files.py
      - src/freemesh/io/files.py
      - src/freemesh/io/gmsh_lock.py
      - src/freemesh/io/places.py
      - src/freemesh/io/policy_files.py
      - src/freemesh/io/progress.py
      - src/freemesh/io/project_domains.py
      - src/freemesh/pipeline/config.py
      - src/freemesh/pipeline/headline.py
      - src/freemesh/pipeline/rounds.py
      - src/freemesh/pipeline/stages/common.py
      - src/freemesh/pipeline/stages/evaluate.py
      - data/evolve/${final_round}/policy.npz
      - domains
    params:
      - evaluate
      - mesher
      - final_round
    outs:
      - data/eval/rows.csv
      - data/eval/report.md
      - data/eval/rounds.csv
      - data/eval/summary.json
    metrics:
      - data/eval/metrics.json:
          cache: false
  baselines:
    cmd: python -m freemesh.pipeline.stages.baselines --out data/baselines
    deps:
      - src/freemesh/assess/baselines.py
      - src/freemesh/assess/metrics.py
      - src/freemesh/errors.py
      - src/freemesh/geom/compiled.py
      - src/freemesh/geom/discretise.py
      - src/freemesh/geom/domain.py
      - src/freemesh/geom/local_size.py
      - src/freemesh/geom/mesh.py
      - src/freemesh/geom/planar.py
      - src/freemesh/geom/quality.py
      - src/freemesh/geom/regions.py
      - src/freemesh/geom/resample.py
      - src/freemesh/geom/ring_checks.py
      - src/freemesh/io/domain_files.py
      - src/freemesh/io/files.py
      - src/freemesh/io/gmsh_lock.py
      - src/freemesh/io/mesh_files.py
      - src/freemesh/io/places.py
      - src/freemesh/io/project_domains.py
      - src/freemesh/pipeline/config.py
      - src/freemesh/pipeline/headline.py
      - src/freemesh/pipeline/stages/baselines.py
      - src/freemesh/pipeline/stages/common.py
      - domains
    params:
      - baselines
    outs:
      - data/baselines/meshes
      - data/baselines/per_domain.json
      - data/baselines/summary.json
    metrics:
      - data/baselines/metrics.json:
          cache: false
