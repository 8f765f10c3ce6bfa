# CSV always; wandb offline by default (logger.wandb.mode=online to sync).
log_every: 500
checkpoint_every: 5000
tensorboard: false
video: true
eval_trials: 10
wandb:
  mode: offline
  project: rus_coach
