# Stage parameters. Issue 4 composes this file from conf/ with Hydra; until then it is edited
# by hand. Each stage reads only its own section.
baselines:
  seed: 0
  methods: [blossom, delquad]
  domains:
    - domains/pentagon.json
    - domains/bracket.json
    - domains/bottleneck.json
    - domains/wedge.json
    - domains/uneven.json
    - domains/plate_hole.json
