# @package _global_
# The paper's recipe plus RLIF's signal: the robot's own step where the coach first stepped in goes into R^c
# with its reward lowered by coaching.reward.intervention_penalty (one rating step of eq. 2's 0..1 scale
# here), so the critics learn that the action the coach corrected was worse, beside the coach's own steps.
# Source: Luo et al., "RLIF: Interactive Imitation Learning as Reinforcement Learning" (ICLR 2024):
# the intervention itself is the (negative) reward.
#   python -m rus_coach.train coaching=rlif +schedule=every_1250 total_steps=30000
coaching:
  reward:
    intervention_penalty: 0.2
