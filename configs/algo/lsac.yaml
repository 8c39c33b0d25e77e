# Default LSAC (lambda = 1): the paper's Table 1 except the temperature, see docs/BENCHMARKS.md
# ("Default algorithm") for the measurement behind the choice; `algo=lsac_paper` is the paper's
# exact settings.
name: lsac
lam: 1.0
hidden: 64            # 2 x 64 (paper: 256), so that a full training fits 30 min here: docs/BENCHMARKS.md
n_hidden_layers: 2
lr: 0.0003
gamma: 0.99
tau: 0.005
alpha: 1.0
auto_alpha: true
batch_size: 512
buffer_size: 2000000
update_every: 1
gradient_steps: 1
reward_scale: 1.0
