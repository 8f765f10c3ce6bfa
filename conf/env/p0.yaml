# Training phantom P0 (the paper trains on P0).
phantom: p0
num_envs: 8
state: quality_features   # paper: the quality network features
reward_source: predicted  # paper: eq. (2) on the predicted rating
max_episode_steps: 50     # paper
eta: 10.0                 # paper
