"""The command-line entry point: `python -m micropush.run [group=option ...] [key=value ...]`.

Composes the Hydra config, validates it against the schemas (one-line errors; a refused run
leaves no directory),
builds the task and controller from their `_target_`s and, in `mode=eval`, rolls out
`eval.episodes` seeded episodes, writing `episodes.csv` and `trace.parquet` to the run directory;
in `mode=train` (controller=resrl) trains the residual policy with SAC into `train.dir`. A job
that fails leaves `error.txt` in its directory; in a multirun the other jobs go on.
"""

from __future__ import annotations

import shutil
import sys
import traceback
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import InstantiationException
from hydra.types import RunMode
from omegaconf import DictConfig

from micropush import loggers, rundir
from micropush.config import CONF_DIR, one_line
from micropush.schema import ConfigError, register, validate
from micropush.sweep_report import SweepReport

register()


def fail(message: str) -> None:
    """Print the one-line error and exit 2 (the message also goes to a job's error.txt)."""
    print(f"micropush: error: {message}", file=sys.stderr)
    exit_ = SystemExit(2)
    exit_.micropush_message = f"micropush: error: {message}\n"
    raise exit_


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    hc = HydraConfig.get()
    out_dir = Path(hc.runtime.output_dir)
    (out_dir / "error.txt").unlink(missing_ok=True)  # a rerun job's earlier failure is not this run's
    # Hydra's record of the run, written once the run is accepted (a refused one leaves none)
    accepted = lambda: rundir.record(out_dir, cfg, hc, list(hc.overrides.task))  # noqa: E731
    try:
        return run_job(cfg, out_dir, dict(hc.runtime.choices), accepted)  # a sweeper (optuna) reads the score
    except BaseException as e:
        from micropush.jobs.eval import Interrupted

        if isinstance(e, (KeyboardInterrupt, Interrupted)) or (isinstance(e, SystemExit) and e.code in (0, None)):
            raise  # an interrupted evaluation has said so and kept its episodes: no error.txt
        if hc.mode != RunMode.MULTIRUN and getattr(e, "micropush_message", None):
            discard(out_dir)  # a refused run (its one line is on stderr) leaves nothing behind
            raise
        # a failed job leaves its reason beside its config; in a sweep the other jobs go on
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "error.txt").write_text(getattr(e, "micropush_message", None) or traceback.format_exc())
        if hc.mode != RunMode.MULTIRUN:
            raise
        if not isinstance(e, SystemExit):
            print(f"micropush: error: job {hc.job.num} failed: {type(e).__name__}: {e} (see {out_dir / 'error.txt'})",
                  file=sys.stderr)


HYDRA_FILES = {".hydra", "run.log"}  # what a run writes before its first result (run.log: with job logging on)


def discard(out_dir: Path) -> None:
    """Remove a refused run's directory, if it holds only what Hydra made, and the folders above
    it that this leaves empty (below the working directory)."""
    if not out_dir.is_dir() or not {p.name for p in out_dir.iterdir()} <= HYDRA_FILES:
        return
    shutil.rmtree(out_dir)
    cwd = Path.cwd().resolve()
    parent = out_dir.resolve().parent
    while parent != cwd and cwd in parent.parents:
        try:
            parent.rmdir()  # only an empty one
        except OSError:
            break
        parent = parent.parent


def run_job(cfg: DictConfig, out_dir: Path, choices: dict, accepted=None) -> float | None:
    """Validate, then dispatch on `mode` with the run directory held (`micropush.rundir`); an
    evaluation returns its `jobs.objective`. `accepted()` is called once the run is accepted
    (it writes Hydra's record)."""
    try:
        validate(cfg)
        rundir.check(out_dir)
    except (ConfigError, rundir.RunDirError) as e:
        fail(str(e))
    try:
        with rundir.exclusive(out_dir):
            return _dispatch(cfg, out_dir, choices, accepted or (lambda: None))
    except rundir.RunDirError as e:
        fail(str(e))


def _dispatch(cfg: DictConfig, out_dir: Path, choices: dict, accepted) -> float | None:
    if cfg.mode == "eval":
        # imported here, not at the top: a refused command line never pays for cvxpy, torch or pandas
        from micropush.build import Builder
        from micropush.jobs.eval import evaluate, non_defaults, objective
        from micropush.summary import summary_table

        try:
            Builder(cfg)()  # surfaces a bad controller or policy before any episode runs
        except (FileNotFoundError, ValueError) as e:  # the constructors' one-line errors
            fail(str(e).strip('"'))
        except InstantiationException as e:
            cause = e.__cause__ if e.__cause__ is not None else e
            if isinstance(cause, (FileNotFoundError, ValueError)):
                fail(str(cause).strip('"'))
            raise
        from micropush.resume_store import ResumeError

        try:
            loggers.check(cfg)  # a logger that cannot be made is refused before anything is written
        except loggers.TrackingError as e:
            fail(str(e))
        logger = None

        def start() -> None:
            nonlocal logger
            accepted()
            logger = start_logger(cfg, out_dir, out_dir.name)

        try:
            episodes = evaluate(cfg, out_dir, choices, accepted=start)
        except ResumeError as e:
            fail(str(e))
        # the summary row names every physics, flow or belief value that is not its group file's
        changed = non_defaults(cfg, choices)
        label = episodes.assign(flow=episodes.flow + (f" ({changed})" if changed else ""))
        table = summary_table(label, ["controller", "curve", "flow"])
        print(table.to_string(float_format=lambda x: f"{x:.3f}"))
        print(f"wrote {out_dir / 'episodes.csv'}")
        loggers.log_config(logger, cfg)
        loggers.log_scalars(logger, table.iloc[0].to_dict(), 0, "eval")
        loggers.close(logger)
        return objective(episodes)
    elif cfg.mode == "train":
        from micropush.jobs.train import TrainJobError, train_job

        try:
            train_job(cfg, out_dir, choices, accepted=accepted)
        except TrainJobError as e:
            fail(str(e))
    else:
        fail(f"mode={cfg.mode!r} is not allowed: must be one of eval, train")


def start_logger(cfg: DictConfig, log_dir: Path, name: str):
    """The run's `logger` (micropush.loggers), or its one-line refusal before anything runs."""
    try:
        return loggers.make_logger(cfg, log_dir, name)
    except loggers.TrackingError as e:
        fail(str(e))


def precheck(args: list[str]) -> None:
    """Compose and validate before Hydra starts, so bad input fails in one line with no output dir.

    Sweep overrides (a,b or ranges) are checked value by value against the other overrides.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.override_parser.overrides_parser import OverridesParser

    inspecting = ("--cfg", "-c", "--config", "-cn", "-cp", "-cd", "--package", "-p", "--info", "-i", "--help", "-h",
                  "--hydra-help", "--shell-completion", "-sc", "--experimental-rerun", "--resolve")
    if any(a.split("=")[0] in inspecting or a.startswith("--config") for a in args):
        return  # Hydra's own inspection flags: let Hydra answer
    plain = [a for a in args if not a.startswith("-")]
    try:
        parsed = OverridesParser.create().parse_overrides(plain)
    except Exception as e:  # noqa: BLE001 - any parse error becomes the one-line message
        fail(one_line(e))
    keys = {o.get_key_element().lstrip("+~") for o in parsed}
    if "experiment" in keys and "hydra.run.dir" in keys and "hydra.sweep.dir" not in keys:
        # every experiment is a multirun: its jobs go under hydra.sweep.dir, never hydra.run.dir
        run_dir = next(o.input_line for o in parsed if o.get_key_element().lstrip("+~") == "hydra.run.dir")
        fail(f"{run_dir} is not allowed with an experiment: an experiment is a multirun, whose jobs go under "
             "hydra.sweep.dir (pass hydra.sweep.dir=<dir>)")
    for o in parsed:
        check_override(o)
    # hydra.* overrides are Hydra's, but its search path decides which group options exist
    # (a user's own config group files): the check composes with it
    fixed = [o.input_line for o in parsed if not o.is_sweep_override()
             and (not o.key_or_group.startswith("hydra") or o.key_or_group == "hydra.searchpath")]
    variants = []
    for o in parsed:
        if o.is_sweep_override() and not o.key_or_group.startswith("hydra"):
            variants += [fixed + [f"{o.get_key_element()}={v}"] for v in o.sweep_string_iterator()]
    # a sweep's fixed overrides alone may lack what each job gets (curve=file with curve.path=a,b)
    variants = variants or [fixed]
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        for overrides in variants:
            check_stress_label(overrides)
            try:
                cfg = compose(config_name="config", overrides=overrides)
            except Exception as e:  # noqa: BLE001
                fail(one_line(e))
            try:
                validate(cfg)
            except ConfigError as e:
                fail(str(e))
            except Exception as e:  # noqa: BLE001 - e.g. an interpolation or type error on access
                fail(one_line(e))


def check_override(o) -> None:
    """The checks one override gets before anything is composed: Hydra's own keys that would
    otherwise be taken as they are (jobs at a time, a run directory), and controller.nominal,
    which only its group option may set."""
    key = o.get_key_element().lstrip("+~")
    if key == "hydra.launcher.n_jobs" and not o.is_sweep_override():
        value = o.value()
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 256:
            fail(f"hydra.launcher.n_jobs={value!r} is not allowed: must be an integer in 1-256 (jobs at a time)")
    if key in ("hydra.run.dir", "hydra.sweep.dir") and not o.is_sweep_override():
        try:  # before Hydra makes it absolute: an empty one would be the working directory
            rundir.check("" if o.value() is None else str(o.value()), key=key, probe=True)
        except rundir.RunDirError as e:
            fail(str(e))
    if key == "controller.nominal":
        # the name must say which MPC controller.mpc is: only its group option sets both
        names = ", ".join(sorted(f.stem for f in (Path(CONF_DIR) / "controller" / "nominal").glob("*.yaml")))
        fail(f"{o.input_line} is not allowed: the nominal MPC is chosen with controller/nominal=<option> "
             f"({names}), which sets controller.nominal and controller.mpc together")


def off_grid_dir(args: list[str]) -> list[str]:
    """`args`, with the sweep sent to a directory of its own where `experiment=<study>` is run with
    settings off the study's grid (micropush.study_grid): the study's own folder, the one its
    rows are published from, holds only sweeps of its grid."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from micropush import study_grid

    if any(a.startswith("-") and a not in ("-m", "--multirun") for a in args):
        return args  # Hydra's inspection flags (--cfg job, --help): nothing runs
    plain = [a for a in args if not a.startswith("-")]
    parsed = OverridesParser.create().parse_overrides(plain)
    keys = {o.get_key_element().lstrip("+~"): o for o in parsed}
    experiment = keys.get("experiment")
    if experiment is None or experiment.is_sweep_override() or "hydra.sweep.dir" in keys:
        return args
    off = study_grid.off_grid(str(experiment.value()), plain)
    if not off:
        return args
    own = study_grid.own_dir(str(experiment.value()), off)
    print(f"micropush: {' '.join(off)} is off the grid of experiment={experiment.value()}: its jobs go to {own}, "
          f"not the study's {study_grid.sweep_dir(str(experiment.value()))}", file=sys.stderr)
    return [*args, f"hydra.sweep.dir={own}"]


def check_stress_label(overrides: list[str]) -> None:
    """A stress option sets plant values and labels its rows with them (stress.axis, stress.level):
    an override of one of those values would leave the label untrue, so it is refused."""
    from omegaconf import OmegaConf

    from micropush.config import flatten

    choice = next((o.split("=", 1)[1] for o in reversed(overrides) if o.split("=", 1)[0] == "stress"), None)
    path = Path(CONF_DIR) / "stress" / f"{choice}.yaml"
    if choice is None or not path.is_file():
        return
    sets = {k: v for k, v in flatten(OmegaConf.to_container(OmegaConf.load(path))).items()
            if not k.startswith(("stress.", "defaults"))}
    for o in overrides:
        key = o.split("=", 1)[0].lstrip("+~")
        if key in sets:
            fail(f"{o} is not allowed with stress={choice}: that stress sets {key}={sets[key]} and labels its rows "
                 f"so; drop one of them (stress=nominal leaves the plant as configured)")


# the groups a user picks, in the order of conf/config.yaml; the studies' own groups come last
USER_GROUPS = ("simulator", "flow", "sensing", "curve", "task", "controller", "controller/nominal", "eval", "train", "reward",
               "logger", "stress", "experiment", "hydra/launcher", "hydra/sweeper")
STUDY_GROUPS = ("variant", "contender", "perception", "recipe")


def print_help() -> None:
    """`--help`: the groups a user picks with their options, then the studies' groups (the schemas'
    internal groups are not listed)."""
    conf = Path(CONF_DIR)

    def options(group: str) -> str:
        if group == "hydra/sweeper":  # the plugins' own options
            return "basic, optuna (experiment=mpc_tuning, pid_tuning)"
        return ", ".join(sorted(p.stem for p in (conf / group).glob("*.yaml")))

    print(__doc__.split("\n\n")[0].replace("\n", " "))
    print("\nusage: python -m micropush.run [-m] [group=option ...] [key=value ...]\n")
    print("== Configuration groups (group=option) ==")
    for group in USER_GROUPS:
        print(f"{group}: {options(group)}")
    print("\n== The studies' groups (set by their experiments: +variant=..., +contender=...) ==")
    for group in STUDY_GROUPS:
        print(f"{group}: {options(group)}")
    print("\nEvery key can be overridden (key=value); python -m micropush.run --cfg job [overrides] prints the composed "
          "config, and --hydra-help Hydra's own flags. README.md and docs/ describe each group.")


def cli() -> None:
    if any(a in ("--help", "-h") for a in sys.argv[1:]):
        print_help()
        return
    precheck(sys.argv[1:])
    sys.argv[1:] = off_grid_dir(sys.argv[1:])
    main()
    if SweepReport.failed:
        sys.exit(1)


if __name__ == "__main__":
    cli()
