# Phantom P1 (with the gel layer); the paper only tests on it.
phantom: p1
num_envs: 8
state: quality_features   # paper: the quality network features
reward_source: predicted  # paper: eq. (2) on the predicted rating
max_episode_steps: 50     # paper
eta: 10.0                 # paper
