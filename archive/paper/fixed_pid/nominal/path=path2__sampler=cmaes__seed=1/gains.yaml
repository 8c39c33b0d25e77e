# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 2.416962
    kmi: 0.29339
    kmd: 6.629666
    kcp: 0.95516
    kci: 0.428774
    kcd: 4.601229
  action:
  - -0.23271
  - -0.608814
  - 0.636955
  - -0.534068
  - -0.71415
  - 0.21085
  search:
    candidates: 69
    episodes: 3
    seed: 1
    sampler: cmaes
    budget_steps: 159351
    env_steps: 161393
    cpu_s: 288.4
    study: path2-cmaes-seed1-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=cmaes__seed=1/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0405
    mean_steps: 803.5
