# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 4.12362
    kmi: 0.305704
    kmd: 4.146655
    kcp: 1.979383
    kci: 0.267821
    kcd: 6.264947
  action:
  - 0.309086
  - -0.592395
  - 0.023865
  - -0.034448
  - -0.821453
  - 0.64867
  search:
    candidates: 97
    episodes: 3
    seed: 1
    sampler: random
    budget_steps: 159351
    env_steps: 161358
    cpu_s: 263.7
    study: path2-random-seed1-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=random__seed=1/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0482
    mean_steps: 809.5
