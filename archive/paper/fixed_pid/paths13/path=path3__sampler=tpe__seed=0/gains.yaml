# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path3:
  gains:
    kmp: 5.297243
    kmi: 0.571579
    kmd: 7.331606
    kcp: 3.649798
    kci: 0.3512
    kcd: 3.289318
  action:
  - 0.681664
  - -0.237894
  - 0.810273
  - 0.780389
  - -0.765867
  - -0.13439
  search:
    candidates: 81
    episodes: 3
    seed: 0
    sampler: tpe
    budget_steps: 159351
    env_steps: 160279
    cpu_s: 288.4
    study: path3-tpe-seed0-3ep-e03a6778eb
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/paths13/path=path3__sampler=tpe__seed=0/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0848
    mean_steps: 724.6
