path: path2
sampler: cmaes
seed: 0
action:
- -0.14208308271042858
- -0.32033662220819603
- 0.5159271411448996
- -0.2697976562909081
- -0.730525804850261
- -0.43848530455239154
gains:
- 2.7024382894621497
- 0.509747533343853
- 6.139504921636843
- 1.4969148046036382
- 0.40421129272460854
- 2.133755842700912
best_objective: 3.985621
search:
  candidates: 74
  episodes: 3
  seed: 0
  sampler: cmaes
  budget_steps: 159351
  env_steps: 160226
  cpu_s: 290.8
  study: path2-cmaes-seed0-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=cmaes__seed=0/study.db
