"""The task: reference curves, waypoint progression, cross-track error, termination, metrics.

Plain numpy; never imports Hydra or torch.
"""
