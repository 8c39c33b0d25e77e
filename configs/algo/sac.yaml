# SAC-PID: the default LSAC without Lyapunov shaping (lambda = 0), everything else equal.
defaults:
  - lsac
  - _self_

name: sac
lam: 0.0
