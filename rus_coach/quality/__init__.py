"""Image-quality network: the RL state (features) and reward (rating) of the paper."""

STATES = ("quality_features", "ground_truth", "features_and_proprio")
"""RL state choices: network features (paper), proprioceptive ground truth, or both concatenated."""
REWARD_SOURCES = ("predicted", "ground_truth")
"""Rating that eq. (2) uses: the network's (paper) or the ground-truth one."""
