# One machine, each job a submitit-managed local process (hydra-submitit-launcher).
# Same interface as the SLURM launcher, so a sweep can be checked locally before a cluster run.
defaults:
  - submitit_local@_here_
timeout_min: 600     # per job: a quick-scale run takes 10-15 min on one CPU core
cpus_per_task: 1     # reproduce.py also sets num_threads=1 per job
tasks_per_node: 1
nodes: 1
