"""What the SAC loop does besides learning, as hooks: the paired validation, the checkpoint and the
export of the policy. `SACTrainer.train` calls each hook's `after_step` after every environment step
(in the order given) and `at_end` once the run has reached `total_steps`.

`at_start` is called once before the loop (a fresh or a resumed run). A hook reads and changes the trainer (micropush.learn.sac.SACTrainer) through its attributes:
`step`, `cfg`, `out`, `log`, `obs` (the observation the next step acts on), `bar` (the progress
bar), and its methods `validate`, `save_checkpoint`, `export`.
"""

from __future__ import annotations

import time


class Hook:
    """Does nothing; a hook overrides what it needs."""

    def at_start(self, trainer) -> None:
        pass

    def after_step(self, trainer) -> None:
        pass

    def at_end(self, trainer) -> None:
        pass


class Validate(Hook):
    """Every `every` steps and at the last one: the policy paired against the MPC alone (a row of
    eval.csv, its episodes in validation.csv, the policy in snapshots/)."""

    def __init__(self, every: int):
        self.every = every

    def after_step(self, trainer) -> None:
        if trainer.step % self.every == 0 or trainer.step == trainer.cfg.total_steps:
            row = trainer.validate()
            trainer.bar.set_postfix(success_diff=f"{row['val_success_diff']:+.2f}", cte_diff=f"{row['val_cte_diff']:+.2f}")


class Checkpoint(Hook):
    """Every `every` steps and at the last one: the whole training state in checkpoint/, and while
    the run goes on, the policy of this checkpoint as policy.pt (its sidecar's steps < total_steps)."""

    def __init__(self, every: int):
        self.every = every

    def at_start(self, trainer) -> None:
        # the wall and CPU time count from this segment's start; CPU time is the process's own
        # (trainings share cores, so wall time alone does not show what one cost)
        self.last_save, self.last_cpu = time.perf_counter(), time.process_time()

    def after_step(self, trainer) -> None:
        if trainer.step % self.every != 0 and trainer.step != trainer.cfg.total_steps:
            return
        # cut the episode here (a time-limit truncation), so that a resumed run, which starts with a
        # fresh episode, replays this run exactly; the reset comes after the save. The cut ends the
        # episode for the return scaler too.
        trainer.episodes += 1
        trainer.rew_scale.end_episode()
        now, cpu = time.perf_counter(), time.process_time()
        trainer.wall_s += now - self.last_save
        trainer.cpu_s += cpu - self.last_cpu
        self.last_save, self.last_cpu = now, cpu
        trainer.save_checkpoint()
        if trainer.step < trainer.cfg.total_steps:
            trainer.export(trainer.out / "policy.pt", trainer.log[-1] if trainer.log else {})
            trainer.obs = trainer.env.reset()["observation"].numpy()


class Export(Hook):
    """At the end: the finished policy as policy.pt, its sidecar with the last validation row."""

    def at_end(self, trainer) -> None:
        trainer.export(trainer.out / "policy.pt", trainer.log[-1] if trainer.log else {})


def default_hooks(cfg, validation) -> list[Hook]:
    """The training job's hooks: validation (where there is one), checkpoint, export."""
    hooks: list[Hook] = [Validate(cfg.validation.every)] if validation is not None else []
    return hooks + [Checkpoint(cfg.checkpoint_every), Export()]
