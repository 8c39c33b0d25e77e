path: path2
sampler: tpe
seed: 0
action:
- 0.019751185458817405
- -0.7503559131801302
- -0.6140191147821863
- -0.7035633676981905
- -0.7520466930525738
- -0.3437285106007789
gains:
- 3.212216234195275
- 0.18723306511490237
- 1.5632225851321455
- 0.6076950962187094
- 0.37192996042113935
- 2.49383165971704
best_objective: 3.98754
search:
  candidates: 81
  episodes: 3
  seed: 0
  sampler: tpe
  budget_steps: 159351
  env_steps: 161161
  cpu_s: 263.4
  study: path2-tpe-seed0-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=tpe__seed=0/study.db
