import numpy as np
import pytest

# The longest tests, started first: `make test` spreads the suite over the cores (pytest-xdist,
# --dist load, which hands out tests in collection order), and one of these started last would
# leave the other workers idle at the end.
FIRST = ("test_make_figures_redraws", "test_calibrate_recovers", "test_each_bad_input", "test_make_tables_redraws",
         "test_an_interrupted_evaluation", "test_a_killed_sweep", "test_kill_and_resume", "test_same_seed_same_numbers",
         "test_tables_and_figures_from_a_small_multirun", "test_smoke_training", "test_lockstep_emulation",
         "test_a_training_and_an_evaluation_reach", "test_a_workbook_is_exported", "test_every_benchmark_runs")


def pytest_collection_modifyitems(config, items):
    def rank(item):
        return next((i for i, name in enumerate(FIRST) if item.name.startswith(name)), len(FIRST))

    items.sort(key=rank)  # stable: the rest keep their order

from micropush.config import make


def make_controller(option: str, **kw):
    """controller=<option> (pid, mpc, excitation, resrl) with the shipped values and nominal model."""
    return make("controller", option, **kw)


def make_task(simulator, waypoints, **kw):
    """The shipped task (conf/task/default.yaml) on `waypoints`, with `kw` replacing its values."""
    return make("task", simulator=simulator, waypoints=waypoints, **kw)


def make_sim(flow="none", **kw):
    """The shipped simulator in flow=<flow> (or a flow object), with `kw` replacing its values."""
    return make("simulator", flow=flow, **kw)


@pytest.fixture
def quiet_sim():
    """A simulator with no flow, no Brownian motion and no sensing noise."""
    return make_sim(diffusion_robot=0.0, diffusion_cell=0.0, position_noise=0.0)


def place(sim, robot, cell, seed=0):
    return sim.reset(np.asarray(robot, float), np.asarray(cell, float), np.random.default_rng(seed))


def ctrl_c_delivered() -> None:
    """A child's preexec_fn: SIGINT at its default, as at a terminal. A suite started in the
    background of a non-interactive shell (`make test &`) inherits SIGINT ignored, and a Python
    started with SIGINT ignored keeps ignoring it: a Ctrl-C test would then test nothing."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)
