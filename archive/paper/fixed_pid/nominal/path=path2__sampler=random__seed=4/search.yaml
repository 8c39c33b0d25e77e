path: path2
sampler: random
seed: 4
action:
- 0.16804058239261951
- -0.5612588841673479
- 0.8041024762846611
- 0.3683593998166663
- -0.8045683289645614
- -0.08095044346186497
gains:
- 3.679327834536751
- 0.329055836874489
- 7.306615028952877
- 2.805136769624166
- 0.29314750655315785
- 3.492388314844913
best_objective: 3.985002
search:
  candidates: 109
  episodes: 3
  seed: 4
  sampler: random
  budget_steps: 159351
  env_steps: 161520
  cpu_s: 262.8
  study: path2-random-seed4-3ep-ae727961c5
  storage: sqlite:////work/wt_run/runs/paper/fixed_pid/nominal/path=path2__sampler=random__seed=4/study.db
