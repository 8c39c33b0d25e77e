path: path2
sampler: tpe
seed: 2
action:
- -0.10898134595046717
- -0.5343595982409877
- -0.4225631040607362
- -0.6315571474328558
- -0.809942425961399
- -0.2792199556400298
gains:
- 2.8067087602560283
- 0.34923030131925925
- 2.338619428554018
- 0.7553078477626455
- 0.2850863610579015
- 2.7389641685678865
best_objective: 3.98703
search:
  candidates: 71
  episodes: 3
  seed: 2
  sampler: tpe
  budget_steps: 159351
  env_steps: 160246
  cpu_s: 262.8
  study: path2-tpe-seed2-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=tpe__seed=2/study.db
