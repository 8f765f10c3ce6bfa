# @package coaching
# Medium-scale coaching schedule (50k steps: the paper's every_10k at a quarter of its length): a session every 2500 env steps.
# Sets coaching.every only; how coaching teaches is the recipe (conf/coaching/, coaching=...).
every: 2500
