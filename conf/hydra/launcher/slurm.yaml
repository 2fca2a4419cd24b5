# Run a sweep's jobs on a SLURM cluster through submitit: add hydra/launcher=slurm to the command,
# e.g. python -m micropush.run -m experiment=alpha_sweep hydra/launcher=slurm hydra.launcher.partition=gpu
defaults:
  - submitit_slurm

timeout_min: 480          # one paper-protocol training is about 3.5 h on 2 CPU cores
cpus_per_task: 2
mem_gb: 8
tasks_per_node: 1
nodes: 1
partition: null           # your cluster's partition
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
