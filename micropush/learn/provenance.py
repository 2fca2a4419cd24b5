"""Where a trained policy came from: the commit and command of each training segment, and the
sidecar (policy.json) that records them with the config, steps, wall time and evaluations."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent.parent


def git_commit() -> str:
    """HEAD of the checkout this code runs from, '-dirty' when tracked files differ ('' outside git)."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, cwd=REPO).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                               text=True, cwd=REPO).stdout.strip()
    except OSError:
        return ""
    return commit + ("-dirty" if commit and dirty else "")


def command_line() -> str:
    return "python -m micropush.run " + " ".join(sys.argv[1:])


def segment(step: int, meta: dict, loss: str, precision: str) -> dict:
    """The record of one start or resume of a training."""
    return {"from_step": step, "commit": meta.get("commit", ""), "loss": loss, "precision": precision,
            "command": meta.get("command", ""), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


def policy_sidecar(meta: dict, segments: list[dict], counters: dict, final_eval: dict) -> dict:
    """policy.json of a finished training. The top-level commit and command are the training's (its
    last segment's); the run that wrote the file (perhaps a rerun that only exports and evaluates)
    is recorded apart, as exported_by."""
    exported_by = {"commit": meta.get("commit", ""), "command": meta.get("command", "")}
    last = segments[-1] if segments else exported_by
    trained = {"commit": last.get("commit", exported_by["commit"]), "command": last.get("command", "unrecorded")}
    return {**meta, **trained, "exported_by": exported_by, **counters, "segments": segments, "final_eval": final_eval}
