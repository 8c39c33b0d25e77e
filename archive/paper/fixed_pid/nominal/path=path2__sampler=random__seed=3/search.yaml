path: path2
sampler: random
seed: 3
action:
- -2.430481233511167e-05
- -0.6444427855194181
- 0.633478561784026
- -1.0
- -0.7301041025343946
- 0.7654250091617921
gains:
- 3.1499234398411446
- 0.2666679108604364
- 6.615588175225305
- 0.0
- 0.4048438461984081
- 6.708615034814811
best_objective: 3.986196
search:
  candidates: 85
  episodes: 3
  seed: 3
  sampler: random
  budget_steps: 159351
  env_steps: 159441
  cpu_s: 259.6
  study: path2-random-seed3-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=random__seed=3/study.db
