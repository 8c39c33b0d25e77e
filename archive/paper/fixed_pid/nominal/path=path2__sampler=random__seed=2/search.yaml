path: path2
sampler: random
seed: 2
action:
- 0.5370447897370169
- -0.27206482498351375
- 0.6521531003364833
- 0.5118253493756681
- -0.6201835981713885
- 0.38028221008619967
gains:
- 4.841691087671603
- 0.5459513812623646
- 6.6912200563627575
- 3.0992419662201196
- 0.5697246027429173
- 5.245072398327559
best_objective: 3.984856
search:
  candidates: 81
  episodes: 3
  seed: 2
  sampler: random
  budget_steps: 159351
  env_steps: 161649
  cpu_s: 263.6
  study: path2-random-seed2-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=random__seed=2/study.db
