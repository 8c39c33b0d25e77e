# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 3.409555
    kmi: 0.144151
    kmd: 3.377483
    kcp: 2.729883
    kci: 0.35036
    kcd: 3.124381
  action:
  - 0.082398
  - -0.807798
  - -0.166054
  - 0.33165
  - -0.766427
  - -0.177795
  search:
    candidates: 91
    episodes: 3
    seed: 0
    sampler: random
    budget_steps: 159351
    env_steps: 161388
    cpu_s: 260.0
    study: path2-random-seed0-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=random__seed=0/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0494
    mean_steps: 808.8
