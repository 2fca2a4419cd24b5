"""The speed-frequency map in the plant, and the robot-only calibration of the actuation: a sweep
simulated on a known map, latency and lag is recovered from its recording; the lab's real sweep
calibrates; bad sweeps are refused in one line, nothing written."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import make_sim

from micropush.rig import recording
from micropush.sim.actuation import Actuator, SpeedMap

ROOT = Path(__file__).resolve().parent.parent
SWEEP = ROOT / "tests" / "data" / "magscope" / "control_action_data.xlsx"
# a robot stuck below 2 Hz, rising, a plateau from 8 to 12 Hz, rising again (px/s)
MAP = {"freq_hz": [0.0, 2.0, 4.0, 8.0, 12.0, 20.0], "speed_px_s": [0.0, 0.0, 20.0, 60.0, 60.0, 120.0]}


def run(*args, timeout=600):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=ROOT, timeout=timeout)


def test_the_map_and_its_inverse_on_the_monotone_part():
    m = SpeedMap(MAP["freq_hz"], MAP["speed_px_s"])
    for f in (2.5, 4.0, 6.3, 13.0, 19.9):
        assert m.frequency(m.speed(f)) == pytest.approx(f)
    assert m.frequency(60.0) == pytest.approx(8.0)  # a plateau is entered at its start
    assert m.speed(1.0) == 0.0 and m.speed(30.0) == 120.0  # stuck; beyond the table, its top speed
    assert m.frequency(10.0) == pytest.approx(3.0) and m.frequency(500.0) == 20.0
    lin = SpeedMap.linear(3.85)
    assert lin.frequency(38.5) == pytest.approx(10.0) and lin.speed(2.0) == pytest.approx(7.7)


@pytest.mark.parametrize("freq,speed,names", [
    ([0.0, 1.0], [0.0], "lists of one length"),
    ([0.0, 2.0, 1.0], [0.0, 1.0, 2.0], "freq_hz must rise"),
    ([0.0, 1.0, 2.0], [0.0, 2.0, 1.0], "speed_px_s never fall"),
    ([1.0, 2.0], [0.0, 1.0], "starts at (0 Hz, 0 px/s)"),
    ([0.0, float("nan")], [0.0, 1.0], "not finite"),
])
def test_a_bad_map_is_refused(freq, speed, names):
    with pytest.raises(ValueError, match=names.replace("(", r"\(").replace(")", r"\)")):
        SpeedMap(freq, speed)


def test_the_plant_rolls_as_its_map_says_and_the_envelope_is_its_inverse():
    """A command of speed v rolls the robot at v (gain 1, no lag, no noise) through the map's
    inverse, in the stuck and the plateau regions as well; the frequency reported is the inverse's;
    a v_max above the map's top speed is refused."""
    sim = make_sim(speed_map=MAP, tau_act=0.0, diffusion_robot=0.0, diffusion_cell=0.0, position_noise=0.0)
    for v in (5.0, 30.0, 45.0):  # within the envelope (v_max 50)
        sim.reset(np.array([0.0, 0.0]), np.array([150.0, 150.0]), np.random.default_rng(0))
        x0 = sim.robot[0]
        sim.step(np.array([v, 0.0]))
        assert (sim.robot[0] - x0) / sim.dt == pytest.approx(v, rel=1e-7)
        assert sim.actuator.frequency == pytest.approx(SpeedMap(**MAP).frequency(v))
    with pytest.raises(ValueError, match="v_max=200 is not allowed with simulator.speed_map"):
        Actuator(200.0, 1e-6, 3.85, 0, MAP)
    r = run("-m", "micropush.run", "controller=pid", "curve=circle", "simulator.v_max=200",
            "+simulator.speed_map={freq_hz:[0,2,4],speed_px_s:[0,0,20]}", "eval.episodes=1", "task.max_steps=5",
            "eval.progress=false", "hydra.run.dir=/tmp/never_written_speed_map")
    assert r.returncode == 2 and "speed_map" in r.stderr and "top speed 20" in r.stderr
    assert not Path("/tmp/never_written_speed_map").exists()


def simulated_sweep(path: Path, latency=3, tau=0.04, seed=0) -> None:
    """A robot-only sweep on the simulator at 24 fps with MAP, `latency` frames and lag `tau`:
    10 s at each of 0, 1, 3, 5, 7, 10, 14, 18 Hz, the heading turning 1.5 rad/s; a recording of
    what state sensing saw, on a jittered clock (each frame 0.8-1.2 of 1/24 s)."""
    rng = np.random.default_rng(seed)
    sim = make_sim(speed_map=MAP, dt=1 / 24, n_sub=16, latency_steps=latency, tau_act=tau, v_max=120.0, half_extent=5000.0)
    sim.reset(np.array([0.0, 0.0]), np.array([4900.0, 4900.0]), rng)
    rows, t, heading = [], 0.0, 0.0
    for f in (0.0, 1.0, 3.0, 5.0, 7.0, 10.0, 14.0, 18.0):
        for _ in range(240):
            dt = rng.uniform(0.8, 1.2) / 24
            obs = sim.observe()
            rows.append({"t": t, "frame": len(rows), "robot_x": obs.p_r[0], "robot_y": obs.p_r[1], "cell_x": np.nan,
                         "cell_y": np.nan, "robot_ok": True, "cell_ok": False, "heading": heading, "freq": f})
            v = SpeedMap(**MAP).speed(f)
            sim.set_interval(dt, 16)  # fine substeps: the plant near its continuous lag
            sim.step(v * np.array([np.cos(heading), np.sin(heading)]))
            heading = (heading + 1.5 * dt + np.pi) % (2 * np.pi) - np.pi
            t += dt
    recording.write(pd.DataFrame(rows), path, {"px_size_um": 0.345, "frame_rate": 24.0, "source": {"kind": "test"}})


def test_a_simulated_sweep_calibrates_to_its_map_latency_and_lag(tmp_path):
    rec = tmp_path / "sweep.parquet"
    simulated_sweep(rec)
    conf = tmp_path / "conf"
    r = run("-m", "micropush.calibrate", f"recordings=[{rec}]", f"out={tmp_path}/cal", "name=swept", f"conf_dir={conf}")
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads((tmp_path / "cal" / "calibration.json").read_text())
    v, iv = rep["values"], rep["intervals"]
    assert v["latency_steps"] == 3 and iv["latency_steps"][0] <= 3 <= iv["latency_steps"][1]
    # the plant moves by each substep's lagged velocity (its end, not its mean): its lag reads half a
    # substep short, h / 2 = 1 / 768 s here
    h = 1 / 24 / 16
    assert abs(v["tau_act"] - 0.04) < 0.005 and iv["tau_act"][0] <= 0.04 <= iv["tau_act"][1] + h
    m = SpeedMap(rep["speed_map"]["freq_hz"], rep["speed_map"]["speed_px_s"])
    for f in (3.0, 5.0, 7.0, 10.0, 14.0, 18.0):
        assert m.speed(f) == pytest.approx(SpeedMap(**MAP).speed(f), rel=0.05, abs=1.5), f
    assert 1.0 <= v["stuck_hz"] < 3.0
    written = (conf / "simulator" / "swept.yaml").read_text()
    assert "speed_map:" in written and "latency_steps: 3" in written
    r = run("-m", "micropush.run", "controller=pid", "curve=circle", "simulator=swept", f"hydra.searchpath=[file://{conf}]",
            "eval.episodes=1", "task.max_steps=20", "eval.progress=false", f"hydra.run.dir={tmp_path}/run")
    assert r.returncode == 0, r.stderr[-2000:]


def test_the_real_sweep_calibrates_its_actuation(tmp_path):
    """The lab's sweep, imported with no edit, calibrated robot-only: four frames late (the motion's
    turn against the heading's says about 0.16 s), a gain of 8-9.5 px/s per Hz, a monotone map, any
    stuck threshold below 3 Hz; held-out steps predicted and reported."""
    rec = tmp_path / "sweep.parquet"
    r = run("-m", "micropush.magscope", "import", str(SWEEP), "-o", str(rec))
    assert r.returncode == 0, r.stderr
    r = run("-m", "micropush.calibrate", f"recordings=[{rec}]", f"out={tmp_path}/cal", "split=even")
    assert r.returncode == 0, r.stderr[-2000:]
    rep = json.loads((tmp_path / "cal" / "calibration.json").read_text())
    assert rep["values"]["latency_steps"] == 4 and 8.0 < rep["values"]["k_px_s_per_hz"] < 9.5
    s = np.asarray(rep["speed_map"]["speed_px_s"])
    assert (np.diff(s) >= 0).all() and rep["values"]["stuck_hz"] < 3
    held = rep["heldout_steps"]
    assert len(held["freq_hz"]) == 20 and "Held out steps (even steps fitted)" in r.stdout
    assert any("2 tracks" in n for n in rep["notes"])


@pytest.mark.parametrize("edit,args,names", [
    (lambda df: df.assign(freq=5.0), [], "holds 1 field frequenc(ies)"),
    (lambda df: df.assign(freq=np.where(df.freq == 0, 1.0, df.freq)), [], "not seen in any frame without a field"),
    (lambda df: df, ["split=third"], "split='third' is not allowed"),
    (lambda df: df, ["split=even", "name=x"], "split=even is not allowed with name=x"),
    (lambda df: df, ["calibration.actuation.latency_frames=[0,100]"], "latency_frames=[0, 100] is not allowed"),
    (lambda df: df, ["calibration.actuation.trim_s=10"], "calibration.actuation.trim_s=10 is not allowed"),
])
def test_a_bad_sweep_is_refused_in_one_line_and_nothing_is_written(tmp_path, edit, args, names):
    rec = tmp_path / "sweep.parquet"
    simulated_sweep(rec)
    df, meta = recording.read(rec)
    recording.write(edit(df), rec, meta)
    conf = tmp_path / "conf"
    r = run("-m", "micropush.calibrate", f"recordings=[{rec}]", f"out={tmp_path}/out", f"conf_dir={conf}", *args)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2 and len(lines) == 1 and names in lines[0], r.stderr
    assert not (tmp_path / "out").exists() and not conf.exists()
