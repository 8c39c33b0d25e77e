# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 3.165289
    kmi: 0.306243
    kmd: 2.94244
    kcp: 0.851268
    kci: 0.4246
    kcd: 3.382036
  action:
  - 0.004854
  - -0.591676
  - -0.273472
  - -0.584748
  - -0.716933
  - -0.109991
  search:
    candidates: 76
    episodes: 3
    seed: 1
    sampler: tpe
    budget_steps: 159351
    env_steps: 161258
    cpu_s: 264.8
    study: path2-tpe-seed1-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=tpe__seed=1/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0315
    mean_steps: 798.1
