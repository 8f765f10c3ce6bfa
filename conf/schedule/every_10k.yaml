# Coaching schedule: a session every 10000 env steps (0: no coaching, eq. 2 only).
# Fields: rus_coach/config.py:ScheduleSection.
every: 10000
max_corrections: 8
mu: 1.0
kl_coef: 1.0
coach_updates: 2
