# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 3.032933
    kmi: 0.279395
    kmd: 1.341094
    kcp: 0.503896
    kci: 0.453518
    kcd: 2.184533
  action:
  - -0.037164
  - -0.627473
  - -0.668866
  - -0.754197
  - -0.697655
  - -0.425123
  search:
    candidates: 82
    episodes: 3
    seed: 0
    sampler: tpe
    budget_steps: 159351
    env_steps: 161181
    cpu_s: 313.9
    study: path2-tpe-seed0-1ep-b2c833e6c2
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/randomized/path=path2__sampler=tpe__seed=0/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.028
    mean_steps: 795.9
