# Tables 7 and 8 are averages over D1, D2 and D3.
domains: []
paper_domains: true
paper_subset: [D1, D2, D3]
baselines: [delquad]
repeats: 1
cleanup: true
pictures: false
