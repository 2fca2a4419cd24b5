# micropush: the defaults list and top-level keys. Physics numbers live in the group files.
defaults:
  - simulator: default
  - flow: poiseuille      # the paper's time-varying flow; flow=none for still fluid
  - sensing: state        # what a controller sees: state (noisy positions), camera (frames -> tracker)
  - curve: clover
  - task: default
  - controller: resrl      # resrl (the shipped alpha = 0.15 clover policy), mpc, mpc_measured, pid
  - eval: default
  - train: sac            # used by mode=train
  - reward: paper         # the training reward's weights (mode=train)
  - logger: csv           # where a run's numbers are mirrored: csv, tensorboard, mlflow, none
  - _self_
  - stress: nominal       # stress=<axis>_<level>: one robustness stress on the plant (conf/stress/)
  - experiment: null      # experiment=<study>: the studies as multiruns (conf/experiment/)
  - override hydra/launcher: local   # hydra/launcher=slurm for a SLURM cluster
  - override hydra/job_logging: none  # the jobs log nothing: no empty run.log in every run directory

mode: eval                # eval: roll out eval.episodes seeded episodes and write the results;
                          # train: SAC for controller=resrl (writes to train.dir, resumable)

hydra:
  # time to the microsecond and the process id: two runs started together never share a directory
  run:
    dir: runs/${now:%Y-%m-%d_%H-%M-%S.%f}-${pid:}_${hydra:runtime.choices.controller}_${curve_label:${hydra:runtime.choices.curve},${oc.select:curve.path,null}}
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d_%H-%M-%S.%f}-${pid:}
    subdir: ${hydra.job.num}_${hydra:runtime.choices.controller}_${curve_label:${hydra:runtime.choices.curve},${oc.select:curve.path,null}}
  job:
    chdir: false
  output_subdir: null     # micropush.run writes .hydra/ itself once the run is accepted (micropush.rundir)
  callbacks:
    sweep_report:         # names the failed jobs of a multirun (each keeps an error.txt)
      _target_: micropush.sweep_report.SweepReport
