# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 3.266528
    kmi: 0.223266
    kmd: 4.182784
    kcp: 2.289425
    kci: 0.348768
    kcd: 4.408187
  action:
  - 0.036993
  - -0.702312
  - 0.032786
  - 0.116793
  - -0.767488
  - 0.160049
  search:
    candidates: 75
    episodes: 3
    seed: 3
    sampler: cmaes
    budget_steps: 159351
    env_steps: 160029
    cpu_s: 282.3
    study: path2-cmaes-seed3-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=cmaes__seed=3/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0456
    mean_steps: 807.0
