# The project's validation domains, and the paper's D1-D10 when ../shared is present.
domains:
  - domains/val_blob.json
  - domains/val_kite.json
  - domains/val_lshape_fine.json
  - domains/val_trapezoid.json
paper_domains: true
paper_subset: null
baselines: [blossom, delquad]
repeats: 1
cleanup: true
pictures: true
