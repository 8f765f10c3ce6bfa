# A SLURM cluster: one sbatch array job per sweep (hydra-submitit-launcher, submitit's SlurmExecutor).
# Every field can be overridden on the command line, e.g.
#   python benchmarks/reproduce.py --scale full --launcher slurm hydra.launcher.partition=gpu
# and any sbatch option missing here goes into additional_parameters.
defaults:
  - submitit_slurm@_here_
partition: null          # SLURM partition (sbatch --partition); null: the cluster's default
account: null            # accounting project (sbatch --account), if the cluster requires one
qos: null                # quality of service (sbatch --qos)
timeout_min: 720         # wall-time limit per job; a full-scale run is ~2-3 h on a GPU node, ~8 h on 4 CPU cores
cpus_per_task: 4         # CPU cores per run (env stepping, imaging, the SAC update on CPU)
gpus_per_node: null      # 1 to train on a GPU (also pass device=cuda)
mem_gb: 16               # per job: replay buffer (200k transitions of 256-d features) + env + networks
nodes: 1
tasks_per_node: 1
array_parallelism: 12    # jobs running at once: the whole Table I sweep (4 policies x 3 seeds)
max_num_timeout: 3       # resubmissions after a timeout; safe because runs use resume=auto
signal_delay_s: 120      # USR1 before the limit, so submitit can requeue
additional_parameters: {}  # any other sbatch option, e.g. {mail-user: me@lab.org, mail-type: END}
setup: null              # shell lines run before the job, e.g. ["module load cuda", "source .venv/bin/activate"]
