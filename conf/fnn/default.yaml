# The defaults of freemesh.learn.fnn.FNNConfig, written by
# `python -m freemesh.pipeline.config --write-conf`: change them there, not here.
# Table 8's best structure
hidden: [64, 128, 64, 32, 16]
# "paper" is eq. 21
loss: classify
lr: 0.001
batch_size: 512
max_epochs: 100
patience: 12
val_fraction: 0.15
# weight of the point's squared error against the type loss
point_weight: 1.0
seed: 0
# Threads of the training kernels (these machines have two cores); speed only, the
# policy is the same with any number.
threads: 2
