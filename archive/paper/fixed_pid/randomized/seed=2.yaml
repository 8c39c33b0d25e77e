# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 1.633221
    kmi: 0.161274
    kmd: 3.754124
    kcp: 0.940771
    kci: 0.442271
    kcd: 3.332329
  action:
  - -0.481517
  - -0.784968
  - -0.073056
  - -0.541087
  - -0.705153
  - -0.123071
  search:
    candidates: 96
    episodes: 3
    seed: 2
    sampler: tpe
    budget_steps: 159351
    env_steps: 159444
    cpu_s: 357.3
    study: path2-tpe-seed2-1ep-b914a4dbdf
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/randomized/path=path2__sampler=tpe__seed=2/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0546
    mean_steps: 811.1
