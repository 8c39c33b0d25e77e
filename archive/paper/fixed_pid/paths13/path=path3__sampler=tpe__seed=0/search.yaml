path: path3
sampler: tpe
seed: 0
action:
- 0.6816644886011568
- -0.23789419897731395
- 0.810272994910189
- 0.7803893929204161
- -0.7658666915106978
- -0.1343898716013469
gains:
- 5.297243139093644
- 0.5715793507670145
- 7.3316056293862655
- 3.649798255486853
- 0.3511999627339534
- 3.2893184879148816
best_objective: 3.98227
search:
  candidates: 81
  episodes: 3
  seed: 0
  sampler: tpe
  budget_steps: 159351
  env_steps: 160279
  cpu_s: 288.4
  study: path3-tpe-seed0-3ep-e03a6778eb
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/paths13/path=path3__sampler=tpe__seed=0/study.db
