# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 3.149923
    kmi: 0.266668
    kmd: 6.615588
    kcp: 0.0
    kci: 0.404844
    kcd: 6.708615
  action:
  - -2.4e-05
  - -0.644443
  - 0.633479
  - -1.0
  - -0.730104
  - 0.765425
  search:
    candidates: 85
    episodes: 3
    seed: 3
    sampler: random
    budget_steps: 159351
    env_steps: 159441
    cpu_s: 259.6
    study: path2-random-seed3-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=random__seed=3/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0446
    mean_steps: 806.5
