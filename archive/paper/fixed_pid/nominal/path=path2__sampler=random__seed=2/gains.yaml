# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 4.841691
    kmi: 0.545951
    kmd: 6.69122
    kcp: 3.099242
    kci: 0.569725
    kcd: 5.245072
  action:
  - 0.537045
  - -0.272065
  - 0.652153
  - 0.511825
  - -0.620184
  - 0.380282
  search:
    candidates: 81
    episodes: 3
    seed: 2
    sampler: random
    budget_steps: 159351
    env_steps: 161649
    cpu_s: 263.6
    study: path2-random-seed2-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=random__seed=2/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0585
    mean_steps: 814.5
