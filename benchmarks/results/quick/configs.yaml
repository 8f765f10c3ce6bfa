# Each run's config.yaml as written, after a '--- # <arm>/seed<k>' line: the packed record of
# rus_coach.analysis.pack, read by rus_coach.analysis.records.
--- # every_1k/seed0
# resolved at commit 7f375b5 from overrides: +schedule=every_1k total_steps=20000 seed=0 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 0
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 1000
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_1k/seed1
# resolved at commit 7f375b5 from overrides: +schedule=every_1k total_steps=20000 seed=1 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 1
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 1000
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_1k/seed2
# resolved at commit 7f375b5 from overrides: +schedule=every_1k total_steps=20000 seed=2 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 2
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 1000
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_2k/seed0
# resolved at commit 7f375b5 from overrides: +schedule=every_2k total_steps=20000 seed=0 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 0
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 2000
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_2k/seed1
# resolved at commit 7f375b5 from overrides: +schedule=every_2k total_steps=20000 seed=1 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 1
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 2000
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_2k/seed2
# resolved at commit 7f375b5 from overrides: +schedule=every_2k total_steps=20000 seed=2 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 2
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 2000
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_500/seed0
# resolved at commit 7f375b5 from overrides: +schedule=every_500 total_steps=20000 seed=0 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 0
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 500
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_500/seed1
# resolved at commit 7f375b5 from overrides: +schedule=every_500 total_steps=20000 seed=1 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 1
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 500
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_500/seed2
# resolved at commit 7f375b5 from overrides: +schedule=every_500 total_steps=20000 seed=2 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 2
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 500
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # none/seed0
# resolved at commit 7f375b5 from overrides: +schedule=none total_steps=20000 seed=0 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 0
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 0
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # none/seed1
# resolved at commit 7f375b5 from overrides: +schedule=none total_steps=20000 seed=1 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 1
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 0
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # none/seed2
# resolved at commit 7f375b5 from overrides: +schedule=none total_steps=20000 seed=2 logger.video=false logger.wandb.mode=disabled resume=auto (identical to the run's own .hydra/config.yaml)
total_steps: 20000
seed: 2
resume: auto
device: cpu
num_threads: null
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
collector:
  frames_per_batch: 16
  init_random_frames: 2000
replay_buffer:
  size: 200000
  batch_size: 256
optim:
  lr: 0.0003
  utd_ratio: 1.0
  target_update_polyak: 0.995
  max_grad_norm: 10.0
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 0
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
