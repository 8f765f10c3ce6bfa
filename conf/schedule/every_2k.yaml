# Quick-scale coaching schedule (scaled with the step budget): a session every 2000 env steps.
# Fields: rus_coach/config.py:ScheduleSection.
every: 2000
max_corrections: 8
mu: 1.0
kl_coef: 1.0
coach_updates: 2
