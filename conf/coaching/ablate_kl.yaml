# @package _global_
# Ablation of the paper's recipe: no KL towards pi_hat (lambda = 0 in eq. 7); R^c's coaching steps and eq. 6 stay.
# Source: the paper's eq. 7 (Raina, Balakuntala et al.), its lambda set to 0.
#   python -m rus_coach.train coaching=ablate_kl +schedule=every_1250 total_steps=30000
coaching:
  update:
    kl_coef: 0.0
