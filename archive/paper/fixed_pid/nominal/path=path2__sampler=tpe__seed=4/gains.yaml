# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 2.502822
    kmi: 0.252839
    kmd: 1.371172
    kcp: 0.324866
    kci: 0.256888
    kcd: 0.736317
  action:
  - -0.205453
  - -0.662881
  - -0.661439
  - -0.841529
  - -0.828741
  - -0.806232
  search:
    candidates: 83
    episodes: 3
    seed: 4
    sampler: tpe
    budget_steps: 159351
    env_steps: 161737
    cpu_s: 273.8
    study: path2-tpe-seed4-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=tpe__seed=4/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0297
    mean_steps: 798.0
