path: path2
sampler: cmaes
seed: 4
action:
- -0.04218844994232018
- -0.6380789109356175
- 0.7131420921340106
- -0.2454690917026332
- -0.7062671890900984
- 0.272984637556809
gains:
- 3.0171063826816913
- 0.27144081679828685
- 6.938225473142743
- 1.546788362009602
- 0.44059921636485233
- 4.837341622715874
best_objective: 3.986428
search:
  candidates: 71
  episodes: 3
  seed: 4
  sampler: cmaes
  budget_steps: 159351
  env_steps: 160854
  cpu_s: 373.1
  study: path2-cmaes-seed4-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=cmaes__seed=4/study.db
