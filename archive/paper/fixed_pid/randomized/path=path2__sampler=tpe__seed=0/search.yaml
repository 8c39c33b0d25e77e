path: path2
sampler: tpe
seed: 0
action:
- -0.03716428275419413
- -0.6274732010674451
- -0.6688657918296754
- -0.7541972399900331
- -0.697654622143527
- -0.425122932193647
gains:
- 3.0329325093242883
- 0.2793950991994162
- 1.3410935430898145
- 0.5038956580204321
- 0.45351806678470946
- 2.1845328576641414
best_objective: 3.987157
search:
  candidates: 82
  episodes: 3
  seed: 0
  sampler: tpe
  budget_steps: 159351
  env_steps: 161181
  cpu_s: 313.9
  study: path2-tpe-seed0-1ep-b2c833e6c2
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/randomized/path=path2__sampler=tpe__seed=0/study.db
