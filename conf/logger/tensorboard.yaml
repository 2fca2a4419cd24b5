# A run's numbers for TensorBoard (TorchRL's TensorboardLogger): tensorboard --logdir runs/tensorboard
# Needs the tracking extra: pip install 'micropush[tracking]' (make setup installs it).
defaults:
  - /schema/logger/tensorboard@_here_
  - _self_

_target_: torchrl.record.loggers.tensorboard.TensorboardLogger
exp_name: null            # null: the run directory's name (one TensorBoard run per micropush run)
log_dir: runs/tensorboard
