seed: 0
methods: [blossom, delquad]
domains:
  - domains/pentagon.json
  - domains/bracket.json
  - domains/bottleneck.json
  - domains/wedge.json
  - domains/uneven.json
  - domains/plate_hole.json
