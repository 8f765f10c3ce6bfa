# Adam on actor, critics and temperature (standard SAC).
lr: 0.0003
utd_ratio: 1.0
target_update_polyak: 0.995
max_grad_norm: 10.0
grad_clip: per_optimizer  # actor, critics, temperature each by its own norm; joint: one norm over all SAC parameters
fused_adam: true       # single-kernel Adam (same update to float rounding)
