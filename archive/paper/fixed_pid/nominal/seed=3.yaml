# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 4.440865
    kmi: 0.2753
    kmd: 7.199219
    kcp: 2.264811
    kci: 0.369266
    kcd: 6.346569
  action:
  - 0.409799
  - -0.632934
  - 0.777585
  - 0.104786
  - -0.753823
  - 0.67015
  search:
    candidates: 68
    episodes: 3
    seed: 3
    sampler: tpe
    budget_steps: 159351
    env_steps: 161340
    cpu_s: 271.1
    study: path2-tpe-seed3-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=tpe__seed=3/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0475
    mean_steps: 808.1
