# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 2.806709
    kmi: 0.34923
    kmd: 2.338619
    kcp: 0.755308
    kci: 0.285086
    kcd: 2.738964
  action:
  - -0.108981
  - -0.53436
  - -0.422563
  - -0.631557
  - -0.809942
  - -0.27922
  search:
    candidates: 71
    episodes: 3
    seed: 2
    sampler: tpe
    budget_steps: 159351
    env_steps: 160246
    cpu_s: 262.8
    study: path2-tpe-seed2-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=tpe__seed=2/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0335
    mean_steps: 800.5
