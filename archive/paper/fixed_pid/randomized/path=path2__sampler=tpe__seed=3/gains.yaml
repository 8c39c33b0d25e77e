# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 1.447707
    kmi: 0.054469
    kmd: 4.303653
    kcp: 0.658635
    kci: 0.376006
    kcd: 5.667602
  action:
  - -0.54041
  - -0.927375
  - 0.06263
  - -0.678714
  - -0.749329
  - 0.491474
  search:
    candidates: 80
    episodes: 3
    seed: 3
    sampler: tpe
    budget_steps: 159351
    env_steps: 160646
    cpu_s: 342.7
    study: path2-tpe-seed3-1ep-611a5fa6b5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/randomized/path=path2__sampler=tpe__seed=3/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.052
    mean_steps: 809.7
