# @package _global_
# coaching=bc with ten times its behaviour-cloning weight: the actor is pulled harder towards the coach's own
# actions on the states the coach saw (still no KL towards pi_hat).
# Why: bc was the most consistent arm of the screen's first two tuning seeds; its weight is the knob that
# sets how much of each update the coach's actions decide. An arm added to the screen after seed 102's look.
# Source: Fujimoto & Gu, "A Minimalist Approach to Offline RL" (TD3+BC, NeurIPS 2021), whose alpha trades the
# RL term against the BC term; Nair et al. (ICRA 2018), a BC loss on demonstrations beside RL.
#   python -m rus_coach.train coaching=bc_strong +schedule=every_1250 total_steps=30000
defaults:
  - bc
  - _self_

coaching:
  update:
    bc_coef: 1.0
