# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 3.017106
    kmi: 0.271441
    kmd: 6.938225
    kcp: 1.546788
    kci: 0.440599
    kcd: 4.837342
  action:
  - -0.042188
  - -0.638079
  - 0.713142
  - -0.245469
  - -0.706267
  - 0.272985
  search:
    candidates: 71
    episodes: 3
    seed: 4
    sampler: cmaes
    budget_steps: 159351
    env_steps: 160854
    cpu_s: 373.1
    study: path2-cmaes-seed4-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=cmaes__seed=4/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.043
    mean_steps: 804.6
