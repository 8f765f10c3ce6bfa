# @package coaching
# Quick-scale coaching schedule (scaled with the step budget, benchmarks/reproduce.py --scale quick): a session every 1000 env steps.
# Sets coaching.every only; how coaching teaches is the recipe (conf/coaching/, coaching=...).
every: 1000
