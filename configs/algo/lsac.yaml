# Default LSAC (lambda = 1): the paper's Table 1 except two choices made by measurement
# (docs/BENCHMARKS.md, "Training time, default width and algorithm"):
# - reward_scale 30 (the paper: 1): with stored rewards of ~0.45 per step a fixed alpha = 1.0
#   lets entropy dominate and the policy stays uniform (algo=lsac_paper); automatic alpha
#   made the policy collapse onto worse tracking; a reward scale keeps alpha = 1.0 and learns;
# - 2 x 64 hidden units (the paper: 256), so that a full training (run.episodes = 200) of a
#   Model 2 on path 2 fits in 30 minutes on one core of the 2-core development machine.
name: lsac
lam: 1.0
hidden: 64
n_hidden_layers: 2
lr: 0.0003
gamma: 0.99
tau: 0.005
alpha: 1.0
auto_alpha: false
batch_size: 512
buffer_size: 2000000
update_every: 1
gradient_steps: 1
reward_scale: 30.0
