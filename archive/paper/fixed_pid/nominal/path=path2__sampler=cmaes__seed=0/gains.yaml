# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 2.702438
    kmi: 0.509748
    kmd: 6.139505
    kcp: 1.496915
    kci: 0.404211
    kcd: 2.133756
  action:
  - -0.142083
  - -0.320337
  - 0.515927
  - -0.269798
  - -0.730526
  - -0.438485
  search:
    candidates: 74
    episodes: 3
    seed: 0
    sampler: cmaes
    budget_steps: 159351
    env_steps: 160226
    cpu_s: 290.8
    study: path2-cmaes-seed0-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=cmaes__seed=0/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0467
    mean_steps: 807.8
