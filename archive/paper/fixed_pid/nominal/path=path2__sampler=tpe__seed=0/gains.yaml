# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 3.212216
    kmi: 0.187233
    kmd: 1.563223
    kcp: 0.607695
    kci: 0.37193
    kcd: 2.493832
  action:
  - 0.019751
  - -0.750356
  - -0.614019
  - -0.703563
  - -0.752047
  - -0.343729
  search:
    candidates: 81
    episodes: 3
    seed: 0
    sampler: tpe
    budget_steps: 159351
    env_steps: 161161
    cpu_s: 263.4
    study: path2-tpe-seed0-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=tpe__seed=0/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0271
    mean_steps: 795.5
