path: path2
sampler: random
seed: 1
action:
- 0.30908581586860817
- -0.5923951688821723
- 0.02386535841201126
- -0.034447527729563485
- -0.8214527458792538
- 0.6486701335058346
gains:
- 4.123620319986116
- 0.3057036233383708
- 4.146654701568645
- 1.9793825681543946
- 0.26782088118111935
- 6.264946507322171
best_objective: 3.985957
search:
  candidates: 97
  episodes: 3
  seed: 1
  sampler: random
  budget_steps: 159351
  env_steps: 161358
  cpu_s: 263.7
  study: path2-random-seed1-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=random__seed=1/study.db
