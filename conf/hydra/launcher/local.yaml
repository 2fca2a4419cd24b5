# Run a sweep's jobs in local processes (the default): one per core on the 2-core reference machine.
defaults:
  - joblib

n_jobs: 2
