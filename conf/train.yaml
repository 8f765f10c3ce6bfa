# python -m rus_coach.train: SAC on the scanning env (rus_coach/config.py documents every field).
# Coaching schedules live in conf/schedule/ and are not in the defaults: select one with +schedule=...
defaults:
  - train_schema
  - env: p0
  - agent: sac
  - collector: default
  - replay_buffer: default
  - optim: adam
  - logger: default
  - _self_

total_steps: 200000   # paper: 200k env steps
seed: 0

hydra:
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
