# @package _global_
# RLPD's symmetric sampling (coaching=rlpd: half of every SAC batch from R^c, no KL) plus coaching=bc's
# behaviour-cloning term on those coach rows: the critics learn from the coach's transitions, and the actor
# is also pulled straight towards the coach's actions on the states the coach saw.
# Why: on tuning seed 101, rlpd reached 50 % of the coach's HQIs soonest and bc next; they act on different
# parts (the critics' data, the actor's loss), so they may add. An arm added to the screen after that look.
# Source: Nair et al., "Overcoming Exploration in Reinforcement Learning with Demonstrations" (ICRA 2018):
# demonstrations in every batch and a BC loss on them; Ball et al. (RLPD, ICML 2023), the symmetric share.
#   python -m rus_coach.train coaching=rlpd_bc +schedule=every_1250 total_steps=30000
defaults:
  - rlpd
  - _self_

coaching:
  update:
    bc_coef: 0.1
