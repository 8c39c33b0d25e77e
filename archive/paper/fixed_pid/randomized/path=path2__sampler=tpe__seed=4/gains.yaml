# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 1.535349
    kmi: 0.081326
    kmd: 4.094504
    kcp: 0.401252
    kci: 0.410297
    kcd: 3.224256
  action:
  - -0.512587
  - -0.891566
  - 0.010989
  - -0.804267
  - -0.726469
  - -0.151512
  search:
    candidates: 87
    episodes: 3
    seed: 4
    sampler: tpe
    budget_steps: 159351
    env_steps: 160135
    cpu_s: 439.7
    study: path2-tpe-seed4-1ep-61efa6a47d
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/randomized/path=path2__sampler=tpe__seed=4/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0508
    mean_steps: 808.4
