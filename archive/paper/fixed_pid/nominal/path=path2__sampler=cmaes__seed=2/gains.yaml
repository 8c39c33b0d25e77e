# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 3.162689
    kmi: 0.260734
    kmd: 2.52498
    kcp: 1.338856
    kci: 0.216246
    kcd: 2.734449
  action:
  - 0.004028
  - -0.652355
  - -0.376548
  - -0.3469
  - -0.855836
  - -0.280408
  search:
    candidates: 76
    episodes: 3
    seed: 2
    sampler: cmaes
    budget_steps: 159351
    env_steps: 161681
    cpu_s: 281.1
    study: path2-cmaes-seed2-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=cmaes__seed=2/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0382
    mean_steps: 803.4
