path: path2
sampler: tpe
seed: 1
action:
- 0.0048537802917497375
- -0.5916760832199996
- -0.27347160969060735
- -0.5847475524349792
- -0.7169330482214953
- -0.10999052127608319
gains:
- 3.1652894079190115
- 0.30624293758500026
- 2.94243998075304
- 0.8512675175082925
- 0.4246004276677571
- 3.382036019150884
best_objective: 3.987402
search:
  candidates: 76
  episodes: 3
  seed: 1
  sampler: tpe
  budget_steps: 159351
  env_steps: 161258
  cpu_s: 264.8
  study: path2-tpe-seed1-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=tpe__seed=1/study.db
