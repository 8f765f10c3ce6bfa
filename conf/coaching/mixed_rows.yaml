# @package _global_
# Coach rows mixed into every SAC batch (pilot round 4, benchmarks/results/pilot_50k/README.md):
# no separate coaching gradient steps; coaching.update.rows rows of R^c join each batch of R and the
# KL applies to them, at 1/8 of the paper recipe's lambda (8x the steps, the same total pull).
# Training episodes run their full length (the q = 5 termination trap, docs/coaching.md): judge it against a
# none run with env.terminate_quality=null too.
# Source: this project's pilot (benchmarks/results/pilot_50k/README.md); mixing follows RLPD (Ball et al. 2023).
#   python -m rus_coach.train coaching=mixed_rows +schedule=every_1k total_steps=50000
coaching:
  update:
    mode: mixed
    kl_coef: 0.125
env:
  terminate_quality: null
