# A run's numbers in a local MLflow store (TorchRL's MLFlowLogger); browse them with
#   mlflow ui --backend-store-uri sqlite:///runs/mlflow.db
# MLflow 3.10 and later keep no plain-folder store: the local store is one SQLite file. Point
# tracking_uri at a tracking server (http://...) to log there instead.
# Needs the tracking extra: pip install 'micropush[tracking]' (make setup installs it).
defaults:
  - /schema/logger/mlflow@_here_
  - _self_

_target_: torchrl.record.loggers.mlflow.MLFlowLogger
exp_name: micropush       # the MLflow experiment; each run is named for its run directory
tracking_uri: sqlite:///runs/mlflow.db
artifact_location: runs/mlartifacts
