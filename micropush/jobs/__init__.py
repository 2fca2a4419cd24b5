"""The two jobs of `python -m micropush.run`: `eval` (mode=eval: seeded episodes into episodes.csv)
and `train` (mode=train: SAC for the residual into train.dir). Each is imported where it runs, so
that an evaluation never imports the training stack."""
