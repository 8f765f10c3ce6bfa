# @package _global_
# Ablation of the paper's recipe: no coach-state reward (w_c = 0 in eq. 6); w_Pi is still learnt, R^c and the
# KL stay.
# Source: the paper's eq. 6 (Raina, Balakuntala et al.), its r_c term removed.
#   python -m rus_coach.train coaching=ablate_rc +schedule=every_1250 total_steps=30000
coaching:
  reward:
    coach_term: false
