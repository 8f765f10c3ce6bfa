# @package coaching
# No coaching (eq. 2 only): the paper's uncoached policy.
# Sets coaching.every only; how coaching teaches is the recipe (conf/coaching/, coaching=...).
every: 0
