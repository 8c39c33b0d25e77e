path: path2
sampler: tpe
seed: 1
action:
- -0.16690203135885234
- -0.7495515956870087
- 0.24816624377379365
- -0.7045963003293101
- -0.6768902863469786
- -0.03188746810667946
gains:
- 2.624258601219615
- 0.18783630323474348
- 5.055073287283864
- 0.6055775843249143
- 0.48466457047953215
- 3.678827621194618
best_objective: 3.986324
search:
  candidates: 75
  episodes: 3
  seed: 1
  sampler: tpe
  budget_steps: 159351
  env_steps: 159643
  cpu_s: 301.7
  study: path2-tpe-seed1-1ep-628e39f572
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/randomized/path=path2__sampler=tpe__seed=1/study.db
