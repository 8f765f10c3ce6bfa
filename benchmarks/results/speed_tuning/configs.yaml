# Each run's config.yaml as written, after a '--- # <arm>/seed<k>' line: the packed record of
# rus_coach.analysis.pack, read by rus_coach.analysis.records.
--- # bc@every_1250/seed101
total_steps: 25000
seed: 101
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.1
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # bc@every_1250/seed102
total_steps: 25000
seed: 102
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.1
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # bc@every_1250/seed103
total_steps: 25000
seed: 103
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.1
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # bc_strong@every_1250/seed101
total_steps: 25000
seed: 101
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 1.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # bc_strong@every_1250/seed102
total_steps: 25000
seed: 102
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 1.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # bc_strong@every_1250/seed103
total_steps: 25000
seed: 103
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 1.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
  resumed:
  - commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
    dirty: false
--- # gated_kl@every_1250/seed101
total_steps: 25000
seed: 101
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: true
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # gated_kl@every_1250/seed102
total_steps: 25000
seed: 102
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: true
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # gated_kl@every_1250/seed103
total_steps: 25000
seed: 103
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: true
    coach_data: segment
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # none/seed101
total_steps: 25000
seed: 101
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 0
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # none/seed102
total_steps: 25000
seed: 102
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 0
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
  resumed:
  - commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
    dirty: false
--- # none/seed103
total_steps: 25000
seed: 103
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 0
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # paper@every_1250/seed101
total_steps: 25000
seed: 101
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # paper@every_1250/seed102
total_steps: 25000
seed: 102
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
  resumed:
  - commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
    dirty: false
--- # paper@every_1250/seed103
total_steps: 25000
seed: 103
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # rlif@every_1250/seed101
total_steps: 25000
seed: 101
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # rlif@every_1250/seed102
total_steps: 25000
seed: 102
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # rlif@every_1250/seed103
total_steps: 25000
seed: 103
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.2
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # rlpd@every_1250/seed101
total_steps: 25000
seed: 101
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: mixed
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 128
    replace_rows: true
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # rlpd@every_1250/seed102
total_steps: 25000
seed: 102
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: mixed
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 128
    replace_rows: true
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # rlpd@every_1250/seed103
total_steps: 25000
seed: 103
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: mixed
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 128
    replace_rows: true
    bc_coef: 0.0
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # rlpd_bc@every_1250/seed101
total_steps: 25000
seed: 101
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: mixed
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 128
    replace_rows: true
    bc_coef: 0.1
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: d920b4700e35495863f14fdd529202b7ef6379c4
  dirty: false
--- # rlpd_bc@every_1250/seed102
total_steps: 25000
seed: 102
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: mixed
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 128
    replace_rows: true
    bc_coef: 0.1
    kl_gate: false
    coach_data: segment
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # rlpd_trajectory@every_1250/seed101
total_steps: 25000
seed: 101
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: mixed
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 128
    replace_rows: true
    bc_coef: 0.0
    kl_gate: false
    coach_data: to_hqi
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # rlpd_trajectory@every_1250/seed102
total_steps: 25000
seed: 102
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: mixed
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 128
    replace_rows: true
    bc_coef: 0.0
    kl_gate: false
    coach_data: to_hqi
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # rlpd_trajectory@every_1250/seed103
total_steps: 25000
seed: 103
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: mixed
    kl_coef: 0.0
    steps: 2
    batch_size: 128
    rows: 128
    replace_rows: true
    bc_coef: 0.0
    kl_gate: false
    coach_data: to_hqi
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
--- # whole_trajectory@every_1250/seed101
total_steps: 25000
seed: 101
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: to_hqi
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # whole_trajectory@every_1250/seed102
total_steps: 25000
seed: 102
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: to_hqi
    buffer_size: 20000
code:
  commit: 8dff152f73a8c8dc492300b1d9da0880e3f7f2e2
  dirty: false
--- # whole_trajectory@every_1250/seed103
total_steps: 25000
seed: 103
resume: auto
resume_other_commit: false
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
  actor:
    _target_: rus_coach.networks.tanh_normal_actor
    hidden_sizes:
    - 256
    - 256
  critic:
    _target_: rus_coach.networks.mlp_critic
    hidden_sizes:
    - 256
    - 256
    layer_norm: true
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
  grad_clip: per_optimizer
  fused_adam: true
logger:
  log_every: 500
  checkpoint_every: 5000
  tensorboard: false
  video: false
  eval_trials: 10
  eval_references: true
  eval_every: 2500
  curve_trials: 10
  curve_seed: 3031
  compare_to: null
  wandb:
    mode: disabled
    project: rus_coach
coaching:
  every: 1250
  coach:
    kind: synthetic
    path: null
    host: 127.0.0.1
    port: 0
    timeout_s: 600.0
    max_corrections: 8
    mu: 1.0
    noise: 0.1
    bias: 0.0
    max_magnitude: 1.0
    reaction_delay: 1
  reward:
    width: 1.0
    max_aux_weight: 0.2
    coach_term: true
    intervention_penalty: 0.0
    cache: true
  expert:
    fit_steps: 200
    action_edge: 0.999
    min_scale: 0.3
    eval_trials: 5
    eval_seed: 515
    cache: true
  update:
    mode: sac
    kl_coef: 1.0
    steps: 2
    batch_size: 128
    rows: 16
    replace_rows: false
    bc_coef: 0.0
    kl_gate: false
    coach_data: to_hqi
    buffer_size: 20000
code:
  commit: 4259d6d5a2d6a27d7303f3ba05f6a8c916fc12fc
  dirty: false
