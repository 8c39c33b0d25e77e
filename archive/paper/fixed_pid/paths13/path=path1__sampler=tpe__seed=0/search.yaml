path: path1
sampler: tpe
seed: 0
action:
- 0.4674331532625448
- -0.6253273318657799
- -0.7677616967852602
- -0.28709538995362055
- -0.7797644908704332
- -0.03210913630157709
gains:
- 4.622414432777016
- 0.28100450110066505
- 0.9405651280196962
- 1.4614544505950777
- 0.3303532636943502
- 3.677985282054007
best_objective: 3.988184
search:
  candidates: 121
  episodes: 3
  seed: 0
  sampler: tpe
  budget_steps: 159351
  env_steps: 160069
  cpu_s: 293.6
  study: path1-tpe-seed0-3ep-a6f59a09f5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/paths13/path=path1__sampler=tpe__seed=0/study.db
