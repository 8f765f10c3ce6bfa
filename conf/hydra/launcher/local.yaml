# One machine, jobs in parallel processes: Hydra's joblib launcher (hydra-joblib-launcher).
# benchmarks/reproduce.py --launcher local selects it and gives each job num_threads=1.
defaults:
  - joblib
n_jobs: 2           # parallel jobs (a 2-core laptop: 2); -1 would use every core
prefer: processes   # each training run in its own process (MuJoCo, numba and torch state are per process)
