trials:
  seed=0:
    overrides:
    - algo.lam=1
    - path=path2
    - control.centre=../fixed_pid/gains.yaml
    - run.episodes=200
    - seed=0
    swept:
      seed: '0'
  seed=1:
    overrides:
    - algo.lam=1
    - path=path2
    - control.centre=../fixed_pid/gains.yaml
    - run.episodes=200
    - seed=1
    swept:
      seed: '1'
  seed=2:
    overrides:
    - algo.lam=1
    - path=path2
    - control.centre=../fixed_pid/gains.yaml
    - run.episodes=200
    - seed=2
    swept:
      seed: '2'
  seed=3:
    overrides:
    - algo.lam=1
    - path=path2
    - control.centre=../fixed_pid/gains.yaml
    - run.episodes=200
    - seed=3
    swept:
      seed: '3'
  seed=4:
    overrides:
    - algo.lam=1
    - path=path2
    - control.centre=../fixed_pid/gains.yaml
    - run.episodes=200
    - seed=4
    swept:
      seed: '4'
