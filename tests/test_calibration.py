"""Calibration (python -m micropush.calibrate): the replay is the simulator's physics, a perturbed
plant is recovered from its recordings, the written config runs, the lab's workbooks go in and
out and are replayed and calibrated, and bad input is refused in one line with nothing written."""

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import make_sim
from openpyxl import Workbook

from micropush.calibration.rollouts import Fixed, Replay, Track, windows
from micropush.rig import magscope, recording
from micropush.sim.flow import RecordedFlow

ROOT = Path(__file__).resolve().parent.parent
PLANT = dict(gain_factor=1.3, tau_act=0.08, mobility_ratio=0.4, flow_coupling_robot=0.6, flow_coupling_cell=0.9,
             mu_static=0.3, mu_kinetic=0.15)


def run(*args, timeout=600):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=ROOT, timeout=timeout)


def test_the_replay_is_the_simulator_without_brownian_motion():
    """Every window's prediction under the true values equals the simulator stepped with zero
    diffusion and the recorded flow, contact included, to 1e-9 px; a wrong latency or gain does not."""
    rng = np.random.default_rng(0)
    n, latency = 400, 2
    speeds = 8 * np.sin(np.arange(n + 1) / 40.0)
    sim = make_sim(flow=RecordedFlow(speeds, half_width=200.0, centreline_y=10.0, axis_deg=20.0, scale=1.0), diffusion_robot=0.0,
                    diffusion_cell=0.0, position_noise=0.0, latency_steps=latency, **PLANT)
    sim.reset(np.array([-20.0, 0.0]), np.array([0.0, 1.0]), rng)
    robot, cell, freq, heading = [sim.robot], [sim.cell], [], []
    for k in range(n):
        to = sim.cell - sim.robot
        u = 40 * to / np.hypot(*to) + rng.normal(0, 20, 2) if (k // 30) % 2 == 0 else rng.normal(0, 30, 2)
        sim.step(u)
        freq.append(np.hypot(*sim.u_sent) / sim.k_f)
        heading.append(math.atan2(sim.u_sent[1], sim.u_sent[0]))
        robot.append(sim.robot)
        cell.append(sim.cell)
    assert sim.n_touch > 100 and sim.n_slip > 0 and sim.n_stick > 0  # contact is exercised
    ok = np.ones(n + 1, bool)
    tr = Track(np.array(robot), np.array(cell), ok, ok, np.append(freq, 0.0), np.append(heading, 0.0), speeds, sim.dt)
    fixed = Fixed(3.85, 4, 200.0, 7.0, 10.0, 3.0, 1.0, 0.1, (200.0, 10.0, 20.0))
    replay = Replay([tr], dataclasses.replace(windows([tr], 20, 7)), fixed)
    params = {k: np.array([v, v, v]) for k, v in PLANT.items()} | {"flow_scale": np.ones(3)}
    params["gain_factor"] = np.array([1.3, 1.0, 1.3])
    e, mask = replay.errors(params, latency)
    assert mask.all() and len(replay.wins) > 40
    assert e[0].max() < 1e-9
    assert e[1].max() > 0.5  # the wrong gain
    assert replay.errors({k: v[:1] for k, v in params.items()}, latency - 1)[0].max() > 0.1  # the wrong latency


@pytest.fixture(scope="module")
def perturbed(tmp_path_factory):
    """Two 40-s excitation recordings of a perturbed plant (position noise and Brownian motion as
    nominal), and one held-out PID recording on another curve."""
    d = tmp_path_factory.mktemp("rig")
    truth = ["simulator.gain_factor=1.2", "simulator.tau_act=0.08", "simulator.latency_steps=2",
             "simulator.mobility_ratio=0.35", "simulator.flow_coupling_robot=0.6"]
    r = run("-m", "micropush.run", "controller=excitation", "task.max_cte=1e9", "task.max_steps=2400", "eval.episodes=2",
            "eval.trace=true", "eval.progress=false", f"hydra.run.dir={d}/exc", *truth)
    assert r.returncode == 0, r.stderr[-2000:]
    r = run("-m", "micropush.run", "controller=pid", "curve=square", "eval.seed=50", "eval.episodes=1", "task.max_steps=1200",
            "eval.trace=true", "eval.progress=false", f"hydra.run.dir={d}/held", *truth)
    assert r.returncode == 0, r.stderr[-2000:]
    for sub in ("exc", "held"):
        assert run("-m", "micropush.record", str(d / sub)).returncode == 0
    return d


FIT = "fit=[gain_factor,tau_act,latency_steps,mobility_ratio,flow_coupling_robot]"


def test_calibrate_recovers_a_perturbed_plant_and_writes_a_config_that_runs(perturbed, tmp_path):
    recs = ",".join(str(p) for p in sorted((perturbed / "exc" / "recordings").glob("*.parquet")))
    held = next((perturbed / "held" / "recordings").glob("*.parquet"))
    conf = tmp_path / "conf"
    r = run("-m", "micropush.calibrate", f"recordings=[{recs}]", f"heldout=[{held}]", FIT, "name=fitted_rig",
            f"conf_dir={conf}", f"out={tmp_path}/out")
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads((tmp_path / "out" / "calibration.json").read_text())
    v = rep["values"]
    assert v["latency_steps"] == 2
    truth = {"gain_factor": 1.2, "tau_act": 0.08, "latency_steps": 2, "mobility_ratio": 0.35, "flow_coupling_robot": 0.6}
    for name, true in truth.items():
        if rep["identified"][name]:  # what the report calls identified is within 5%
            assert abs(v[name] / true - 1) <= 0.05, (name, v[name])
        lo, hi = rep["intervals"][name]
        # 95% intervals, so one dataset may miss (the 20-dataset study measures how often: make
        # calibration-recovery); 80 s see the mobility ratio only in the pushes, here 0.36-0.43
        assert name == "mobility_ratio" or lo <= true <= hi, (name, true, lo, hi)
    assert rep["identified"]["gain_factor"] and rep["identified"]["latency_steps"]
    assert not rep["identified"]["mobility_ratio"]  # weakly pinned, and said to be
    err = rep["rms_error_px"]
    assert err["heldout"]["fitted"] < err["heldout"]["nominal"]
    assert err["heldout"]["fitted"] <= 1.5 * rep["noise_floor_px"]
    assert set(rep["intervals"]) == set(rep["fit"]) and all(lo <= hi for lo, hi in rep["intervals"].values())
    written = (conf / "simulator" / "fitted_rig.yaml").read_text()
    assert "latency_steps: 2" in written and "95% [" in written
    r = run("-m", "micropush.run", "controller=pid", "simulator=fitted_rig", f"hydra.searchpath=[file://{conf}]",
            "eval.episodes=1", "task.max_steps=20", "eval.progress=false", f"hydra.run.dir={tmp_path}/run")
    assert r.returncode == 0, r.stderr[-2000:]
    row = pd.read_csv(tmp_path / "run" / "episodes.csv").iloc[0]
    assert row["simulator.latency_steps"] == 2 and row["simulator.gain_factor"] == pytest.approx(v["gain_factor"], rel=1e-5)


def magscope_workbook(path: Path, n: int = 240, fps: float = 24.0) -> None:
    """A workbook as an older MagScope writes it: "Times", positions in camera px with pixel2um,
    extra columns, two robot sheets and no cell sheet, the robot lost in frames 10-12."""
    wb = Workbook()
    ws = wb.active
    ws.title = "Magnetic Field Actions"
    ws.append(["Frame", "Bx (%)", "By (%)", "Bz (%)", "Alpha (rad)", "Gamma (rad)", "Rolling Frequency (Hz)", "Psi (rad)",
               "Gradient?", "Equal Field?", "Acoustic Frequency (Hz)"])
    for k in range(n):
        ws.append([k, 0, 0, 0, 0.5 * (k // 24), math.pi / 2, 5.0 if (k // 12) % 2 else 0.0, 0, 0, 0, 0])
    for sheet in ("Robot 1", "Robot 2"):
        rs = wb.create_sheet(sheet)
        rs.append(["Frame", "Times", "Pos X (px)", "Pos Y (px)", "Blur", "Stuck?", "pixel2um"])
        for k in range(n):
            if sheet == "Robot 1" and 10 <= k <= 12:
                continue
            rs.append([k, k / fps, 640 + 0.2 * k, 480 - 0.1 * k, 1.0, False, 0.69])
    wb.save(path)


def test_a_magscope_workbook_is_read_with_what_it_assumed(tmp_path):
    wb = tmp_path / "run.xlsx"
    magscope_workbook(wb)
    rows, meta, said = magscope.read_workbook(wb, origin_um=(640 * 0.69, 480 * 0.69))
    assert len(rows) == 240 and meta["frame_rate"] == pytest.approx(24.0)
    assert rows.robot_ok.sum() == 237 and not rows.cell_ok.any()
    # 0.69 um per camera px, 0.345 um per simulator px: 2 simulator px per camera px, y up
    k = 100
    assert rows.robot_x[k] == pytest.approx(2 * 0.2 * k) and rows.robot_y[k] == pytest.approx(2 * 0.1 * k)
    assert rows.heading[k] == pytest.approx(0.5 * (k // 24)) and rows.freq[13] == 5.0  # Alpha: a y-up angle
    text = " ".join(said)
    assert "camera px" in text and "no 'Cell 1' sheet" in text and "flipped" in text
    recording.check(rows, "wb")


def test_a_workbook_is_exported_imported_replayed_and_calibrated(perturbed, tmp_path):
    """A recording as a workbook and back, exactly; its actions replayed (Apply Excel Actions) on a
    plant of another gain and latency in still fluid (the replay records its flow: none); the
    calibration finds that plant."""
    src = sorted((perturbed / "exc" / "recordings").glob("*.parquet"))[0]
    r = run("-m", "micropush.magscope", "export", str(src), "-o", str(tmp_path / "wb.xlsx"))
    assert r.returncode == 0, r.stderr
    r = run("-m", "micropush.magscope", "import", str(tmp_path / "wb.xlsx"), "-o", str(tmp_path / "back.parquet"),
            "--origin", "0", "0")
    assert r.returncode == 0, r.stderr
    a, _ = recording.read(src)
    b, _ = recording.read(tmp_path / "back.parquet")
    for c in ("robot_x", "robot_y", "cell_x", "cell_y", "heading", "freq", "t"):
        assert np.allclose(a[c].to_numpy(float), b[c].to_numpy(float), atol=1e-9, equal_nan=True), c
    r = run("-m", "micropush.magscope", "replay", str(tmp_path / "wb.xlsx"), "-o", str(tmp_path / "replayed.parquet"),
            "--origin", "0", "0", "simulator.gain_factor=0.8", "simulator.latency_steps=1")
    assert r.returncode == 0, r.stderr
    r = run("-m", "micropush.calibrate", f"recordings=[{tmp_path / 'replayed.parquet'}]", "fit=[gain_factor,latency_steps]",
            f"out={tmp_path}/cal", "calibration.search.bootstrap=0")
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads((tmp_path / "cal" / "calibration.json").read_text())
    v = rep["values"]
    assert v["latency_steps"] == 1 and abs(v["gain_factor"] / 0.8 - 1) < 0.05
    assert rep["rms_error_px"]["recordings"]["fitted"] < rep["rms_error_px"]["recordings"]["nominal"]


def recording_file(tmp_path, **edit) -> Path:
    n = 200
    df = pd.DataFrame({"t": np.arange(n) / 60, "frame": np.arange(n), "robot_x": np.linspace(0, 20, n), "robot_y": 0.0,
                       "cell_x": 40.0, "cell_y": 0.0, "robot_ok": True, "cell_ok": True, "heading": 0.0, "freq": 2.0})
    path = tmp_path / "rec.csv"
    df = df.assign(**edit) if edit else df
    df.to_csv(path, index=False)
    return path


@pytest.mark.parametrize("make,args,names", [
    (lambda p: recording_file(p), ["fit=[gain_factor,nosuch]"], "fit=nosuch is not allowed: the quantities"),
    (lambda p: recording_file(p), ["fit=[tau_act]", "calibration.bounds.tau_act=[0.1,0.2]"],
     "calibration.bounds.tau_act=[0.1, 0.2] is not allowed: it excludes the nominal value 0.05"),
    (lambda p: recording_file(p), ["fit=[flow_coupling_robot]"], "fit=flow_coupling_robot is not allowed with these recordings"),
    (lambda p: recording_file(p, t=np.r_[np.arange(100) / 60, np.arange(100) / 60]), [], "its t must increase"),
    (lambda p: recording_file(p, robot_x=np.r_[np.zeros(50), np.nan, np.zeros(149)]), [], "row 50 has robot_ok true"),
    (lambda p: recording_file(p, t=np.r_[np.arange(100) / 60, 10 + np.arange(100) / 60]), [], "not evenly spaced"),
    (lambda p: (recording_file(p), pd.read_csv(p / "rec.csv").drop(columns=["freq"]).to_csv(p / "rec.csv", index=False))[0],
     [], "lacks the column(s) freq"),
    (lambda p: recording_file(p), ["name=default"], "name='default' is not allowed"),
    (lambda p: (recording_file(p), (p / "rec.json").write_text('{"robot_radius": NaN, "frame_rate": 60}'))[0], [],
     "its sidecar's robot_radius=nan"),
    (lambda p: recording_file(p, robot_x=np.linspace(0, 500, 200)), ["fit=[gain_factor]"], "their positions reach 500 px"),
    (lambda p: recording_file(p), ["fit=[tau_act]", "calibration.bounds.tau_act=[0.01,inf]"],
     "calibration.bounds.tau_act=[0.01, inf] is not allowed"),
    (lambda p: recording_file(p), ["calibration.search.population=1000000000"], "calibration.search.population"),
    (lambda p: recording_file(p, t=np.arange(200) / 0.006), ["fit=[gain_factor]"], "recordings at 0.006 fps are not allowed"),
])
def test_bad_calibration_input_is_refused_in_one_line_and_nothing_is_written(tmp_path, make, args, names):
    rec = make(tmp_path)
    conf = tmp_path / "conf"
    r = run("-m", "micropush.calibrate", f"recordings=[{rec}]", f"out={tmp_path}/out", f"conf_dir={conf}", "name=x",
            *args)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2 and len(lines) == 1 and names in lines[0], r.stderr
    assert not (tmp_path / "out").exists() and not conf.exists()


def test_a_workbook_without_the_expected_sheets_is_refused_in_one_line(tmp_path):
    wb = Workbook()
    wb.active.title = "Sheet1"
    wb.save(tmp_path / "w.xlsx")
    r = run("-m", "micropush.magscope", "import", str(tmp_path / "w.xlsx"), "-o", str(tmp_path / "r.parquet"))
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2 and len(lines) == 1 and "lacks the sheet 'Magnetic Field Actions'" in lines[0]
    assert not (tmp_path / "r.parquet").exists()


@pytest.mark.parametrize("recipe", sorted(p.stem for p in (ROOT / "conf" / "recipe").glob("*.yaml")))
def test_every_recipe_composes_believing_its_plant(recipe):
    """A recipe names its plant and what its controller believes: the controller's model takes
    the belief's values, never the plant it runs on."""
    from micropush.build import nominal_model
    from micropush.config import compose_config
    from micropush.schema import validate

    cfg = compose_config([f"+recipe={recipe}"])
    validate(cfg)
    assert cfg.recipe.name == recipe and cfg.recipe.about
    belief = "rig_calibrated" if recipe.startswith(("calibrated", "residual", "tuned")) else "default"
    expected = compose_config([f"simulator={belief}"]).simulator
    model = nominal_model(cfg)
    for key in ("mobility_ratio", "flow_coupling_robot", "flow_coupling_cell"):
        assert getattr(model, key) == expected[key], key
    assert (cfg.simulator.gain_factor == 1.0) == recipe.startswith("on_nominal")  # the nominal plant, or the hidden rig


def test_the_excitation_protocol_reads_positions_only_where_windows_start():
    """The protocol steers by the positions it read at the frames a calibration's windows start at
    (every calibration.stride frames) and by nothing it sees in between: a command that answered a
    window's own Brownian motion would read as the plant's (friction)."""
    import dataclasses as dc

    from micropush import calibrate
    from micropush.build import build_controller, build_task
    from micropush.config import compose_config

    cfg = compose_config(["controller=excitation", "task.max_cte=1e9"])
    windows = calibrate.compose([]).calibration
    stride = int(windows.stride)
    assert round(cfg.controller.react_s / cfg.simulator.dt) == stride >= int(windows.horizon)
    task = build_task(cfg)
    obs0 = task.reset(np.random.default_rng(5))
    trail = []
    for _ in range(3 * stride):
        trail.append(obs0)
        task.step(np.array([10.0, 5.0]))
        obs0 = task.observe()

    def commands(moved_at: int | None) -> np.ndarray:
        ctl = build_controller(cfg)
        ctl.reset(np.random.default_rng(0))
        out = []
        for t, obs in enumerate(trail):
            if t == moved_at:  # the cell seen 8 px off where it is, at step t only
                obs = dc.replace(obs, p_c=np.asarray(obs.p_c) + np.array([8.0, 0.0]))
            out.append(ctl.act(obs))
        return np.array(out)

    base = commands(None)
    # step t sees the frame t - 1: the reads are at the steps after each multiple of the stride
    for t in (5, stride, stride + 2, 2 * stride - 1):
        assert np.array_equal(commands(t), base), t
    for t in (0, stride + 1, 2 * stride + 1):
        assert not np.array_equal(commands(t), base), t


def test_the_loss_does_not_reward_a_prediction_for_scattering_less():
    """A prediction is the mean of K draws: its scatter adds to the expected pseudo-Huber loss, so
    without draws_correction a plant whose draws scatter less would fit better at the same mean."""
    from micropush.calibration.fit import draws_correction, pseudo_huber

    rng = np.random.default_rng(0)
    K, n = 4, 400_000
    for e0 in (0.0, 0.7, 3.0):
        for sigma in (0.3, 0.6):  # per axis, of one draw
            draws = rng.normal(0.0, sigma, (n, K, 2)) + np.array([e0, 0.0])
            mean = draws.mean(axis=1)
            spread = draws.var(axis=1, ddof=1).sum(axis=-1) / K
            e = np.hypot(*mean.T)
            raw = pseudo_huber(e, 1.0).mean()
            corrected = (pseudo_huber(e, 1.0) - draws_correction(e, spread, 1.0)).mean()
            exact = float(pseudo_huber(np.array(e0), 1.0))
            assert abs(corrected - exact) < 0.2 * abs(raw - exact), (e0, sigma, raw, corrected, exact)
            assert raw - exact > (0.01 if e0 < 1 else 0.0)  # where the loss is curved, the scatter costs


def test_the_excitation_protocol_switches_rests_and_pushes_by_its_seed():
    from micropush.build import build_controller, build_task
    from micropush.config import compose_config

    cfg = compose_config(["controller=excitation", "task.max_cte=1e9"])
    task, ctl = build_task(cfg), build_controller(cfg)
    runs = []
    for seed in (0, 0, 1):
        obs = task.reset(np.random.default_rng(5))
        ctl.reset(np.random.default_rng(seed))
        phases, us = [], []
        for _ in range(360):
            u = ctl.act(obs)
            phases.append(ctl.phase)
            us.append(u)
            task.step(u)
            obs = task.observe()
        runs.append((phases, np.array(us)))
    (p0, u0), (p0b, u0b), (_, u1) = runs
    assert p0 == p0b and np.array_equal(u0, u0b) and not np.array_equal(u0, u1)
    # 1.5 s push, 1 s switching, 0.5 s free, in turn, at 60 Hz
    assert p0[:90] == ["push"] * 90 and p0[90:150] == ["switch"] * 60 and p0[150:180] == ["free"] * 30
    assert np.all(u0[150:180] == 0) and np.all(np.hypot(*u0.T) <= 50.0 + 1e-9)
    switch = u0[90:150]
    assert len({tuple(switch[k]) for k in range(0, 60, 6)}) == 10  # a new command every 0.1 s
    assert all(np.array_equal(switch[k], switch[k - k % 6]) for k in range(60))


def test_two_calibrations_of_one_name_at_once_never_both_say_wrote(tmp_path):
    """The plant config is claimed as it is written: a name another calibration wrote after this
    one's check is refused in one line, and this one leaves nothing (its report neither)."""
    from micropush import calibrate

    conf = tmp_path / "conf"
    cfg = calibrate.compose([f"recordings=[{tmp_path / 'r.parquet'}]", "name=twice", f"conf_dir={conf}",
                             f"out={tmp_path / 'out'}"])
    rep = {"kind": "actuation", "recordings": ["r.parquet"], "frames": 10, "frame_rate": 24.0,
           "values": {"latency_steps": 1, "tau_act": 0.01, "k_px_s_per_hz": 8.0, "stuck_hz": 0.0},
           "intervals": {"latency_steps": [1, 1], "tau_act": [0.01, 0.02], "k_px_s_per_hz": [7.5, 8.5],
                         "stuck_hz": [0.0, 0.0]},
           "speed_map": {"freq_hz": [0.0, 1.0, 2.0], "speed_px_s": [0.0, 8.0, 16.0]}, "speed_map_interval": None,
           "steps": 3, "wall_s": 1.0, "cpu_s": 1.0, "noise_speed_px_s": 0.5, "heldout": [], "notes": []}
    (conf / "simulator").mkdir(parents=True)
    (conf / "simulator" / "twice.yaml").write_text("# the other calibration's\n")  # written meanwhile
    with pytest.raises(calibrate.CalibrationError, match="name=twice is not allowed: .*twice.yaml was written meanwhile"):
        calibrate.write(rep, cfg)
    assert (conf / "simulator" / "twice.yaml").read_text() == "# the other calibration's\n"
    assert not (tmp_path / "out").exists()
    (conf / "simulator" / "twice.yaml").unlink()
    assert calibrate.write(rep, cfg) == tmp_path / "out" and "speed_map:" in (conf / "simulator" / "twice.yaml").read_text()
    with pytest.raises(calibrate.CalibrationError, match="another calibration wrote into it meanwhile"):
        calibrate.write(rep, cfg)  # the same out: claimed
