# LSAC exactly as the paper's Table 1: fixed temperature alpha = 1.0, reward scale 1,
# 2 x 256 hidden ReLU, Adam 3e-4, gamma 0.99, chi 0.005, batch 512, buffer 2e6, one gradient
# step per environment step.
name: lsac_paper
lam: 1.0
hidden: 256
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
reward_scale: 1.0
