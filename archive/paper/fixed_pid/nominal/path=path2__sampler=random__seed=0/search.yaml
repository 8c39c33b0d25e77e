path: path2
sampler: random
seed: 0
action:
- 0.08239845170000215
- -0.8077980641123281
- -0.16605351079468803
- 0.33165043684719
- -0.7664266178221151
- -0.17779457439012603
gains:
- 3.409555122855007
- 0.1441514519157539
- 3.3774832812815134
- 2.7298833955367394
- 0.3503600732668274
- 3.124380617317521
best_objective: 3.985644
search:
  candidates: 91
  episodes: 3
  seed: 0
  sampler: random
  budget_steps: 159351
  env_steps: 161388
  cpu_s: 260.0
  study: path2-random-seed0-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=random__seed=0/study.db
