# A run's numbers as CSV (micropush.loggers.CSVLogger, which writes TorchRL's CSVLogger's files;
# micropush/loggers.py says what is logged): <log_dir>/<exp_name>/scalars/<name>.csv, one
# `step,value` line per entry.
defaults:
  - /schema/logger/csv@_here_
  - _self_

_target_: micropush.loggers.CSVLogger
exp_name: logs            # the folder under log_dir
log_dir: null             # null: the run's directory (a training's train.dir)
