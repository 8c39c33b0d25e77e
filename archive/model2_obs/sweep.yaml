trials:
  env.obs_commands=2__seed=0:
    overrides:
    - path=path2
    - run.episodes=400
    - env.obs_commands=2
    - seed=0
    swept:
      env.obs_commands: '2'
      seed: '0'
  env.obs_commands=2__seed=1:
    overrides:
    - path=path2
    - run.episodes=400
    - env.obs_commands=2
    - seed=1
    swept:
      env.obs_commands: '2'
      seed: '1'
  env.obs_commands=2__seed=2:
    overrides:
    - path=path2
    - run.episodes=400
    - env.obs_commands=2
    - seed=2
    swept:
      env.obs_commands: '2'
      seed: '2'
  env.obs_commands=0__seed=0:
    overrides:
    - path=path2
    - run.episodes=400
    - env.obs_commands=0
    - seed=0
    swept:
      env.obs_commands: '0'
      seed: '0'
  env.obs_commands=0__seed=1:
    overrides:
    - path=path2
    - run.episodes=400
    - env.obs_commands=0
    - seed=1
    swept:
      env.obs_commands: '0'
      seed: '1'
  env.obs_commands=0__seed=2:
    overrides:
    - path=path2
    - run.episodes=400
    - env.obs_commands=0
    - seed=2
    swept:
      env.obs_commands: '0'
      seed: '2'
