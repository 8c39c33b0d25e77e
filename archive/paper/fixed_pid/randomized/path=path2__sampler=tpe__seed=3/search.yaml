path: path2
sampler: tpe
seed: 3
action:
- -0.5404104777998885
- -0.9273746246188745
- 0.06263042132134883
- -0.6787144989143189
- -0.7493292606394691
- 0.4914741193179868
gains:
- 1.4477069949303512
- 0.05446903153584409
- 4.303653206351463
- 0.6586352772256462
- 0.3760061090407963
- 5.66760165340835
best_objective: 3.983806
search:
  candidates: 80
  episodes: 3
  seed: 3
  sampler: tpe
  budget_steps: 159351
  env_steps: 160646
  cpu_s: 342.7
  study: path2-tpe-seed3-1ep-611a5fa6b5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/randomized/path=path2__sampler=tpe__seed=3/study.db
