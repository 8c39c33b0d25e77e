# written by `lsacpid search-gains --save`: per path, the best search of an --out folder (its best.yaml)
# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path1:
  gains:
    kmp: 4.622414
    kmi: 0.281005
    kmd: 0.940565
    kcp: 1.461454
    kci: 0.330353
    kcd: 3.677985
  action:
  - 0.467433
  - -0.625327
  - -0.767762
  - -0.287095
  - -0.779764
  - -0.032109
  search:
    candidates: 121
    episodes: 3
    seed: 0
    sampler: tpe
    budget_steps: 159351
    env_steps: 160069
    cpu_s: 293.6
    study: path1-tpe-seed0-3ep-a6f59a09f5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/paths13/path=path1__sampler=tpe__seed=0/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0213
    mean_steps: 443.1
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
