"""The physics: actuation and speed envelope, flow, overdamped robot-cell dynamics, sensing.

Plain numpy; never imports Hydra or torch.
"""
