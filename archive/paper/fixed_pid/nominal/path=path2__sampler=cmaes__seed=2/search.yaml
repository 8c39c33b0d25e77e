path: path2
sampler: cmaes
seed: 2
action:
- 0.00402839307217806
- -0.6523550338976492
- -0.37654802963817324
- -0.34689972804387414
- -0.8558357338530074
- -0.2804081942203759
gains:
- 3.162689438177361
- 0.26073372457676314
- 2.5249804799653983
- 1.3388555575100578
- 0.21624639922048894
- 2.7344488619625715
best_objective: 3.986455
search:
  candidates: 76
  episodes: 3
  seed: 2
  sampler: cmaes
  budget_steps: 159351
  env_steps: 161681
  cpu_s: 281.1
  study: path2-cmaes-seed2-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=cmaes__seed=2/study.db
