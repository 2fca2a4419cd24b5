"""Learning: the TorchRL environment, networks, SAC training, checkpoints. Torch lives here."""
