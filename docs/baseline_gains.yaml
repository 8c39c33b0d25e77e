# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path1:
  gains:
    kmp: 3.0
    kmi: 0.424202
    kmd: 0.286133
    kcp: 0.504277
    kci: 0.197423
    kcd: 0.47511
  action:
  - 1.0
  - 0.414007
  - -0.713867
  - -0.495723
  - -0.341922
  - -0.04978
  search:
    candidates: 12
    episodes: 2
    seed: 0
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0121
    mean_steps: 434.7
path2:
  gains:
    kmp: 3.0
    kmi: 0.404162
    kmd: 0.405446
    kcp: 0.176713
    kci: 0.173507
    kcd: 0.672216
  action:
  - 1.0
  - 0.347207
  - -0.594554
  - -0.823287
  - -0.421644
  - 0.344432
  search:
    candidates: 12
    episodes: 2
    seed: 0
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0227
    mean_steps: 787.5
path3:
  gains:
    kmp: 3.0
    kmi: 0.404162
    kmd: 0.405446
    kcp: 0.176713
    kci: 0.173507
    kcd: 0.672216
  action:
  - 1.0
  - 0.347207
  - -0.594554
  - -0.823287
  - -0.421644
  - 0.344432
  search:
    candidates: 12
    episodes: 2
    seed: 0
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0317
    mean_steps: 686.5
