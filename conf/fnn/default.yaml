hidden: [64, 128, 64, 32, 16]   # Table 8's best
loss: classify                  # or "paper" (eq. 21)
lr: 0.001
batch_size: 512
max_epochs: 100
patience: 12
val_fraction: 0.15
point_weight: 1.0
seed: 0
threads: 2
