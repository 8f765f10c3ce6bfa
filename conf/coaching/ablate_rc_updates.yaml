# @package _global_
# Ablation of the paper's recipe: no coaching gradient steps on R^c (and so no KL); coaching reaches training
# through eq. 6's reward weights and coach-state reward only. The run says so before it starts.
# Source: the paper's Algorithm 1 (Raina, Balakuntala et al.), its updates on R^c removed.
#   python -m rus_coach.train coaching=ablate_rc_updates +schedule=every_1250 total_steps=30000
coaching:
  update:
    steps: 0
