path: path2
sampler: tpe
seed: 4
action:
- -0.5125874846389756
- -0.8915655811988812
- 0.010988668003058033
- -0.8042672311041166
- -0.7264689182388018
- -0.1515115349953855
gains:
- 1.5353494233872267
- 0.08132581410083911
- 4.094504105412384
- 0.401252176236561
- 0.41029662264179734
- 3.224256167017535
best_objective: 3.984617
search:
  candidates: 87
  episodes: 3
  seed: 4
  sampler: tpe
  budget_steps: 159351
  env_steps: 160135
  cpu_s: 439.7
  study: path2-tpe-seed4-1ep-61efa6a47d
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/randomized/path=path2__sampler=tpe__seed=4/study.db
