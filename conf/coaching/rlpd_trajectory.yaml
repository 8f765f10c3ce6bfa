# @package _global_
# RLPD's symmetric sampling (coaching=rlpd) on a larger R^c: each session's whole executed corrected
# trajectory, from the session's start to its HQI (coaching=whole_trajectory's coach_data), goes into R^c
# instead of the preferred segment alone.
# Why: R^c holds few rows (coaching.csv's coach_buffer_rows: a few per session), so half of every batch is
# drawn from few transitions; the path that led to the HQI gives that half more of the coach's own states.
# An arm added to the screen after the look at tuning seed 101.
# Source: Ball et al., "Efficient Online RL with Offline Data" (RLPD, ICML 2023), symmetric sampling; this
# project's whole_trajectory variant (issue 40, "what goes into R^c").
#   python -m rus_coach.train coaching=rlpd_trajectory +schedule=every_1250 total_steps=30000
defaults:
  - rlpd
  - _self_

coaching:
  update:
    coach_data: to_hqi
