trials:
  algo.lam=1__seed=0:
    overrides:
    - path=path2
    - sim=randomized
    - run.episodes=200
    - algo.lam=1
    - seed=0
    swept:
      algo.lam: '1'
      seed: '0'
  algo.lam=1__seed=1:
    overrides:
    - path=path2
    - sim=randomized
    - run.episodes=200
    - algo.lam=1
    - seed=1
    swept:
      algo.lam: '1'
      seed: '1'
  algo.lam=1__seed=2:
    overrides:
    - path=path2
    - sim=randomized
    - run.episodes=200
    - algo.lam=1
    - seed=2
    swept:
      algo.lam: '1'
      seed: '2'
  algo.lam=1__seed=3:
    overrides:
    - path=path2
    - sim=randomized
    - run.episodes=200
    - algo.lam=1
    - seed=3
    swept:
      algo.lam: '1'
      seed: '3'
  algo.lam=1__seed=4:
    overrides:
    - path=path2
    - sim=randomized
    - run.episodes=200
    - algo.lam=1
    - seed=4
    swept:
      algo.lam: '1'
      seed: '4'
  algo.lam=0__seed=0:
    overrides:
    - path=path2
    - sim=randomized
    - run.episodes=200
    - algo.lam=0
    - seed=0
    swept:
      algo.lam: '0'
      seed: '0'
  algo.lam=0__seed=1:
    overrides:
    - path=path2
    - sim=randomized
    - run.episodes=200
    - algo.lam=0
    - seed=1
    swept:
      algo.lam: '0'
      seed: '1'
  algo.lam=0__seed=2:
    overrides:
    - path=path2
    - sim=randomized
    - run.episodes=200
    - algo.lam=0
    - seed=2
    swept:
      algo.lam: '0'
      seed: '2'
  algo.lam=0__seed=3:
    overrides:
    - path=path2
    - sim=randomized
    - run.episodes=200
    - algo.lam=0
    - seed=3
    swept:
      algo.lam: '0'
      seed: '3'
  algo.lam=0__seed=4:
    overrides:
    - path=path2
    - sim=randomized
    - run.episodes=200
    - algo.lam=0
    - seed=4
    swept:
      algo.lam: '0'
      seed: '4'
