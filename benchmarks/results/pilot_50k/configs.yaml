# Each run's config.yaml as written, after a '--- # <arm>/seed<k>' line: the packed record of
# rus_coach.analysis.pack, read by rus_coach.analysis.records.
--- # every_1k_v2_noterm_mixed_kl0.125_ln/seed0
# resolved at commit aa36bcc from overrides: +schedule=every_1k schedule.coach_step=mixed schedule.kl_coef=0.125 agent.critic_layer_norm=true optim.grad_clip=per_optimizer env.terminate_quality=null total_steps=50000 num_threads=1 logger.video=false logger.wandb.mode=disabled seed=0
# overrides as documented in benchmarks/results/pilot_50k/README.md (round 4, trained at commits 623f27b-16a569a;
# conf/ and rus_coach/config.py are the same at 16a569a and aa36bcc); the run kept no .hydra folder to check against
total_steps: 50000
seed: 0
resume: null
device: cpu
num_threads: 1
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
  terminate_quality: null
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
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 1000
  max_corrections: 8
  mu: 1.0
  kl_coef: 0.125
  coach_updates: 2
  coach_step: mixed
  coach_rows: 16
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  cache_coach_reward: true
  coach_states: desired
  coach_reward_width: 1.0
  reward_weights: anchored
  max_aux_weight: 0.2
  expert_action_edge: 0.999
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_1k_v2_noterm_mixed_kl0.125_ln/seed1
# resolved at commit aa36bcc from overrides: +schedule=every_1k schedule.coach_step=mixed schedule.kl_coef=0.125 agent.critic_layer_norm=true optim.grad_clip=per_optimizer env.terminate_quality=null total_steps=50000 num_threads=1 logger.video=false logger.wandb.mode=disabled seed=1
# overrides as documented in benchmarks/results/pilot_50k/README.md (round 4, trained at commits 623f27b-16a569a;
# conf/ and rus_coach/config.py are the same at 16a569a and aa36bcc); the run kept no .hydra folder to check against
total_steps: 50000
seed: 1
resume: null
device: cpu
num_threads: 1
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
  terminate_quality: null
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
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 1000
  max_corrections: 8
  mu: 1.0
  kl_coef: 0.125
  coach_updates: 2
  coach_step: mixed
  coach_rows: 16
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  cache_coach_reward: true
  coach_states: desired
  coach_reward_width: 1.0
  reward_weights: anchored
  max_aux_weight: 0.2
  expert_action_edge: 0.999
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_1k_v2_noterm_mixed_kl0.125_ln/seed2
# resolved at commit aa36bcc from overrides: +schedule=every_1k schedule.coach_step=mixed schedule.kl_coef=0.125 agent.critic_layer_norm=true optim.grad_clip=per_optimizer env.terminate_quality=null total_steps=50000 num_threads=1 logger.video=false logger.wandb.mode=disabled seed=2
# overrides as documented in benchmarks/results/pilot_50k/README.md (round 4, trained at commits 623f27b-16a569a;
# conf/ and rus_coach/config.py are the same at 16a569a and aa36bcc); the run kept no .hydra folder to check against
total_steps: 50000
seed: 2
resume: null
device: cpu
num_threads: 1
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
  terminate_quality: null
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
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 1000
  max_corrections: 8
  mu: 1.0
  kl_coef: 0.125
  coach_updates: 2
  coach_step: mixed
  coach_rows: 16
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  cache_coach_reward: true
  coach_states: desired
  coach_reward_width: 1.0
  reward_weights: anchored
  max_aux_weight: 0.2
  expert_action_edge: 0.999
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # every_1k_v2_noterm_mixed_kl0.125_ln/seed3
# resolved at commit aa36bcc from overrides: +schedule=every_1k schedule.coach_step=mixed schedule.kl_coef=0.125 agent.critic_layer_norm=true optim.grad_clip=per_optimizer env.terminate_quality=null total_steps=50000 num_threads=1 logger.video=false logger.wandb.mode=disabled seed=3
# overrides as documented in benchmarks/results/pilot_50k/README.md (round 4, trained at commits 623f27b-16a569a;
# conf/ and rus_coach/config.py are the same at 16a569a and aa36bcc); the run kept no .hydra folder to check against
total_steps: 50000
seed: 3
resume: null
device: cpu
num_threads: 1
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
  terminate_quality: null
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
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 1000
  max_corrections: 8
  mu: 1.0
  kl_coef: 0.125
  coach_updates: 2
  coach_step: mixed
  coach_rows: 16
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  cache_coach_reward: true
  coach_states: desired
  coach_reward_width: 1.0
  reward_weights: anchored
  max_aux_weight: 0.2
  expert_action_edge: 0.999
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # none_noterm_ln/seed0
# resolved at commit aa36bcc from overrides: agent.critic_layer_norm=true optim.grad_clip=per_optimizer env.terminate_quality=null total_steps=50000 num_threads=1 logger.video=false logger.wandb.mode=disabled seed=0
# overrides as documented in benchmarks/results/pilot_50k/README.md (round 4, trained at commits 623f27b-16a569a;
# conf/ and rus_coach/config.py are the same at 16a569a and aa36bcc); the run kept no .hydra folder to check against
total_steps: 50000
seed: 0
resume: null
device: cpu
num_threads: 1
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
  terminate_quality: null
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
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 0
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_step: sac
  coach_rows: 16
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  cache_coach_reward: true
  coach_states: desired
  coach_reward_width: 1.0
  reward_weights: anchored
  max_aux_weight: 0.2
  expert_action_edge: 0.999
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # none_noterm_ln/seed1
# resolved at commit aa36bcc from overrides: agent.critic_layer_norm=true optim.grad_clip=per_optimizer env.terminate_quality=null total_steps=50000 num_threads=1 logger.video=false logger.wandb.mode=disabled seed=1
# overrides as documented in benchmarks/results/pilot_50k/README.md (round 4, trained at commits 623f27b-16a569a;
# conf/ and rus_coach/config.py are the same at 16a569a and aa36bcc); the run kept no .hydra folder to check against
total_steps: 50000
seed: 1
resume: null
device: cpu
num_threads: 1
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
  terminate_quality: null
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
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 0
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_step: sac
  coach_rows: 16
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  cache_coach_reward: true
  coach_states: desired
  coach_reward_width: 1.0
  reward_weights: anchored
  max_aux_weight: 0.2
  expert_action_edge: 0.999
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # none_noterm_ln/seed2
# resolved at commit aa36bcc from overrides: agent.critic_layer_norm=true optim.grad_clip=per_optimizer env.terminate_quality=null total_steps=50000 num_threads=1 logger.video=false logger.wandb.mode=disabled seed=2
# overrides as documented in benchmarks/results/pilot_50k/README.md (round 4, trained at commits 623f27b-16a569a;
# conf/ and rus_coach/config.py are the same at 16a569a and aa36bcc); the run kept no .hydra folder to check against
total_steps: 50000
seed: 2
resume: null
device: cpu
num_threads: 1
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
  terminate_quality: null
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
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 0
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_step: sac
  coach_rows: 16
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  cache_coach_reward: true
  coach_states: desired
  coach_reward_width: 1.0
  reward_weights: anchored
  max_aux_weight: 0.2
  expert_action_edge: 0.999
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
--- # none_noterm_ln/seed3
# resolved at commit aa36bcc from overrides: agent.critic_layer_norm=true optim.grad_clip=per_optimizer env.terminate_quality=null total_steps=50000 num_threads=1 logger.video=false logger.wandb.mode=disabled seed=3
# overrides as documented in benchmarks/results/pilot_50k/README.md (round 4, trained at commits 623f27b-16a569a;
# conf/ and rus_coach/config.py are the same at 16a569a and aa36bcc); the run kept no .hydra folder to check against
total_steps: 50000
seed: 3
resume: null
device: cpu
num_threads: 1
eval_seed: 2024
env:
  phantom: p0
  num_envs: 8
  state: quality_features
  reward_source: predicted
  max_episode_steps: 50
  eta: 10.0
  terminate_quality: null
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
  wandb:
    mode: disabled
    project: rus_coach
schedule:
  every: 0
  max_corrections: 8
  mu: 1.0
  kl_coef: 1.0
  coach_updates: 2
  coach_step: sac
  coach_rows: 16
  coach_batch_size: 128
  coach_buffer_size: 20000
  expert_fit_steps: 200
  kl_states: coach
  cache_coach_reward: true
  coach_states: desired
  coach_reward_width: 1.0
  reward_weights: anchored
  max_aux_weight: 0.2
  expert_action_edge: 0.999
  expert_min_scale: 0.3
  noise: 0.1
  bias: 0.0
  max_magnitude: 1.0
  reaction_delay: 1
