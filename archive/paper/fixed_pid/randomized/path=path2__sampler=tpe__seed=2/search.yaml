path: path2
sampler: tpe
seed: 2
action:
- -0.48151702727655393
- -0.7849681128023328
- -0.07305577902405197
- -0.5410874582993097
- -0.7051529037390323
- -0.1230712407886922
gains:
- 1.6332213640788553
- 0.1612739153982504
- 3.754124094952589
- 0.940770710486415
- 0.4422706443914516
- 3.3323292850029693
best_objective: 3.984244
search:
  candidates: 96
  episodes: 3
  seed: 2
  sampler: tpe
  budget_steps: 159351
  env_steps: 159444
  cpu_s: 357.3
  study: path2-tpe-seed2-1ep-b914a4dbdf
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/randomized/path=path2__sampler=tpe__seed=2/study.db
