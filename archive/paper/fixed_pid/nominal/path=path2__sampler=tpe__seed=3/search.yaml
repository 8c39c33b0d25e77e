path: path2
sampler: tpe
seed: 3
action:
- 0.40979856904243217
- -0.6329338689347601
- 0.7775850100237535
- 0.1047856766551887
- -0.7538227306356861
- 0.670149639197698
gains:
- 4.4408654924836615
- 0.2752995982989299
- 7.199219290596202
- 2.2648106371431367
- 0.3692659040464709
- 6.346568628951252
best_objective: 3.985766
search:
  candidates: 68
  episodes: 3
  seed: 3
  sampler: tpe
  budget_steps: 159351
  env_steps: 161340
  cpu_s: 271.1
  study: path2-tpe-seed3-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=tpe__seed=3/study.db
