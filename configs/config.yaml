# Top-level config. `lsacpid train KEY=VALUE ...` overrides any key below (Hydra grammar);
# `algo=sac`, `robot=...`, `sim=...` pick a file of that group. See README "Config reference".
defaults:
  - lsacpid_schema   # typed schema of every node (lsacpid/config.py)
  - algo: lsac
  - robot: p3at
  - sim: default
  - _self_

# A name under configs/paths/ (path1, path2, path3) or a path YAML file anywhere on disk.
# (A plain key rather than a defaults-list group, so that any file can be used.)
path: path1
seed: 0

run:
  name: ""            # run folder name; "" -> <path>_<algo>_s<seed>
  out_dir: runs
  episodes: 200       # training budget in episodes (0: none, then run.env_steps); see docs/BENCHMARKS.md
  env_steps: 0        # training budget in environment steps (0: none)
  eval_every: 25      # deterministic evaluation every N episodes (0: never)
  eval_episodes: 5
  checkpoint_every: 10
  torch_threads: 1
