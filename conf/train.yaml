# python -m rus_coach.train: SAC on the scanning env (rus_coach/config.py documents every field).
# Coaching: the recipe (conf/coaching/, default paper) says how coaching teaches; how often comes from
# conf/schedule/, not in the defaults (no coaching): select one with +schedule=...
defaults:
  - train_schema
  - env: p0
  - agent: sac
  - collector: default
  - replay_buffer: default
  - optim: adam
  - logger: default
  - coaching: paper
  - coach: synthetic      # who coaches: conf/coach/ (coach=replay coaching.coach.path=RUN/corrections.jsonl)
  - override hydra/job_logging: train_log   # train.log opened at its first line, not before the checks
  - _self_

total_steps: 200000   # paper: 200k env steps
seed: 0

hydra:
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  # Nothing is written before the config is accepted: Hydra's .hydra/ copy of the command is written by
  # rus_coach.train once it is (hydra.output_subdir=null on the command line: none; another name: Hydra's, early),
  # and RunFolders notes what of the run folder exists, so that a refused start removes what Hydra made
  # (rus_coach/cli/run_folder.py).
  output_subdir: null
  callbacks:
    run_folders:
      _target_: rus_coach.cli.run_folder.RunFolders
