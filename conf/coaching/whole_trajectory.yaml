# @package _global_
# The paper's recipe with the whole executed corrected trajectory in R^c, from the session's start to the
# best image of the preferred segment, not the preferred segment alone: more coach rows per session, and
# they show the way to the high-quality view from where the episode started.
# Source: the paper's Algorithm 1 stores "segments of preferred trajectories"; the longer piece is this
# project's variant (issue 40, "what goes into R^c").
#   python -m rus_coach.train coaching=whole_trajectory +schedule=every_1250 total_steps=30000
coaching:
  update:
    coach_data: to_hqi
