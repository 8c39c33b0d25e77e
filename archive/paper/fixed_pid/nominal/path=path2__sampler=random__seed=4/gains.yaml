# lsacpid baseline gains, per path (physical units; written by `lsacpid baseline --save`)
path2:
  gains:
    kmp: 3.679328
    kmi: 0.329056
    kmd: 7.306615
    kcp: 2.805137
    kci: 0.293148
    kcd: 3.492388
  action:
  - 0.168041
  - -0.561259
  - 0.804102
  - 0.368359
  - -0.804568
  - -0.08095
  search:
    candidates: 109
    episodes: 3
    seed: 4
    sampler: random
    budget_steps: 159351
    env_steps: 161520
    cpu_s: 262.8
    study: path2-random-seed4-3ep-ae727961c5
    storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=random__seed=4/study.db
  test:
    trials: 20
    successes: 20
    mean_abs_em: 0.0538
    mean_steps: 812.2
