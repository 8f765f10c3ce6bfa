# Each run's config.yaml as written, after a '--- # <arm>/seed<k>' line: the packed record of
# rus_coach.analysis.pack, read by rus_coach.analysis.records.
--- # every_1250/seed0
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_1250/seed1
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_1250/seed2
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_1250/seed3
total_steps: 50000
seed: 3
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_1250/seed4
total_steps: 50000
seed: 4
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_2500/seed0
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 2500
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_2500/seed1
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 2500
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_2500/seed2
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 2500
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_2500/seed3
total_steps: 50000
seed: 3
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 2500
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_2500/seed4
total_steps: 50000
seed: 4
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 2500
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_5k/seed0
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 5000
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_5k/seed1
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 5000
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_5k/seed2
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 5000
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_5k/seed3
total_steps: 50000
seed: 3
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 5000
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # every_5k/seed4
total_steps: 50000
seed: 4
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 5000
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # none/seed0
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 0
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # none/seed1
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 0
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # none/seed2
total_steps: 50000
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 0
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # none/seed3
total_steps: 50000
seed: 3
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 0
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
--- # none/seed4
total_steps: 50000
seed: 4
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
  terminate_quality: 5
agent:
  hidden_sizes:
  - 256
  - 256
  gamma: 0.99
  alpha_init: 1.0
  target_entropy: null
  num_qvalue_nets: 2
  critic_layer_norm: true
  fused_loss: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 0
  coach:
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    buffer_size: 20000
