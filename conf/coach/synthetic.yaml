# @package coaching.coach
# The scripted sonographer (rus_coach/coaching/coach.py), the default
kind: synthetic
