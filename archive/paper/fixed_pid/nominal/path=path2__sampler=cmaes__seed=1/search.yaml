path: path2
sampler: cmaes
seed: 1
action:
- -0.23271042980825152
- -0.6088136496304426
- 0.6369545985933789
- -0.5340681066234911
- -0.714150465922389
- 0.21084977430698237
gains:
- 2.416962146104008
- 0.29338976277716805
- 6.629666124303184
- 0.9551603814218431
- 0.42877430111641657
- 4.601229142366533
best_objective: 3.986363
search:
  candidates: 69
  episodes: 3
  seed: 1
  sampler: cmaes
  budget_steps: 159351
  env_steps: 161393
  cpu_s: 288.4
  study: path2-cmaes-seed1-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=cmaes__seed=1/study.db
