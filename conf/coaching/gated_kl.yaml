# @package _global_
# The paper's recipe with the KL of eq. 7 gated by pi_hat's measured quality: after each session pi_hat and
# the actor are judged on the same short evaluation (coaching.expert.eval_trials), and the KL pulls only
# while pi_hat finds at least as many HQIs per trial as the actor (no pull towards a worse policy).
# Source: the paper's eq. 7 (Raina, Balakuntala et al.); the gate answers the measurement in issue 40 that
# pi_hat scans at 2.9-13.8 HQIs per trial against the actor's 38-41.
#   python -m rus_coach.train coaching=gated_kl +schedule=every_1250 total_steps=30000
coaching:
  update:
    kl_gate: true
