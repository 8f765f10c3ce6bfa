# @package _global_
# Behaviour cloning of the coach's actions on R^c rows instead of the KL towards pi_hat: pi_hat is a model of
# the coach fitted on R^c, and it scans far worse than the actor for most of training (issue 40), so the
# KL pulls towards a worse policy; the BC term pulls towards the coach's own actions on the states it saw.
# Source: Fujimoto & Gu, "A Minimalist Approach to Offline RL" (TD3+BC, NeurIPS 2021), the BC regulariser
# on the actor; IWR / HG-DAgger-style learning from interventions (Mandlekar et al. 2020; Kelly et al. 2019).
#   python -m rus_coach.train coaching=bc +schedule=every_1250 total_steps=30000
coaching:
  update:
    kl_coef: 0.0
    bc_coef: 0.1
