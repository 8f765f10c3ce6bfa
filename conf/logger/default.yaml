# CSV always; wandb offline by default (logger.wandb.mode=online to sync).
log_every: 500
checkpoint_every: 5000
tensorboard: false
video: true
eval_trials: 10
wandb:
  mode: offline
  project: rus_coach
eval_every: 2500     # learning-speed evaluations during training (eval_curve.csv), own seed; 0: none
curve_trials: 10
