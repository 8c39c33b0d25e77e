path: path2
sampler: cmaes
seed: 3
action:
- 0.03699297556012082
- -0.7023118411386864
- 0.03278605450334604
- 0.11679269024741679
- -0.7674881959170237
- 0.16004927003118774
gains:
- 3.2665278730143803
- 0.2232661191459852
- 4.1827835207385515
- 2.2894250150072044
- 0.3487677061244645
- 4.408187226118513
best_objective: 3.985739
search:
  candidates: 75
  episodes: 3
  seed: 3
  sampler: cmaes
  budget_steps: 159351
  env_steps: 160029
  cpu_s: 282.3
  study: path2-cmaes-seed3-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=cmaes__seed=3/study.db
