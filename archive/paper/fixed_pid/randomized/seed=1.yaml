# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 2.624259
    kmi: 0.187836
    kmd: 5.055073
    kcp: 0.605578
    kci: 0.484665
    kcd: 3.678828
  action:
  - -0.166902
  - -0.749552
  - 0.248166
  - -0.704596
  - -0.67689
  - -0.031887
  search:
    candidates: 75
    episodes: 3
    seed: 1
    sampler: tpe
    budget_steps: 159351
    env_steps: 159643
    cpu_s: 301.7
    study: path2-tpe-seed1-1ep-628e39f572
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/randomized/path=path2__sampler=tpe__seed=1/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0406
    mean_steps: 802.4
