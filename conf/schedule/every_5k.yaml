# @package coaching
# The paper's coaching schedule: a session every 5000 env steps.
# Sets coaching.every only; how coaching teaches is the recipe (conf/coaching/, coaching=...).
every: 5000
