rounds: 3
search: best
max_samples: 400000
domains:
  - domains/pentagon.json
  - domains/bracket.json
  - domains/bottleneck.json
  - domains/wedge.json
  - domains/uneven.json
  - domains/plate_hole.json
  - domains/gear.json
  - domains/triangle_sharp.json
  - domains/two_holes.json
  - domains/comb.json
  - domains/blob.json
  - domains/annulus.json
validation_domains:
  - domains/val_blob.json
  - domains/val_kite.json
  - domains/val_lshape_fine.json
  - domains/val_trapezoid.json
