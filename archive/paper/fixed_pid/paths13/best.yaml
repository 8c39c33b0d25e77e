path1:
  sampler: tpe
  seed: 0
  folder: path=path1__sampler=tpe__seed=0
  rule: the sampler with the highest IQM over its search seeds of the test success
    rate, ties broken by the lowest IQM of the test mean |e_m|, then by the order
    random, tpe, cmaes; its best search by the search's own score, the highest best
    objective over the search trials (then the lowest seed), so that the gains are
    not picked on the test trials they are then reported on
  samplers:
    tpe:
      seeds: 1
      success_rate_iqm: 1.0
      mean_abs_em_iqm: 0.021295
path3:
  sampler: tpe
  seed: 0
  folder: path=path3__sampler=tpe__seed=0
  rule: the sampler with the highest IQM over its search seeds of the test success
    rate, ties broken by the lowest IQM of the test mean |e_m|, then by the order
    random, tpe, cmaes; its best search by the search's own score, the highest best
    objective over the search trials (then the lowest seed), so that the gains are
    not picked on the test trials they are then reported on
  samplers:
    tpe:
      seeds: 1
      success_rate_iqm: 1.0
      mean_abs_em_iqm: 0.084809
