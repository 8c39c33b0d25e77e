path: path2
sampler: tpe
seed: 4
action:
- -0.20545339607990218
- -0.6628812032155943
- -0.6614391051361347
- -0.841528963795294
- -0.828741450517535
- -0.806232389198589
gains:
- 2.502821802348308
- 0.25283909758830425
- 1.3711716241986545
- 0.3248656242196474
- 0.2568878242236975
- 0.7363169210453618
best_objective: 3.987415
search:
  candidates: 83
  episodes: 3
  seed: 4
  sampler: tpe
  budget_steps: 159351
  env_steps: 161737
  cpu_s: 273.8
  study: path2-tpe-seed4-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=tpe__seed=4/study.db
