"""Bad input gets one line that names the bad value, and a refused run writes nothing."""

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# (command-line arguments, what the one line must name)
BAD = [
    (["simulator.latency_steps=1000000000"], "simulator.latency_steps=1000000000"),
    (["simulator.latency_steps=3000"], "task.max_steps=3000"),
    (["curve.n_waypoints=10000000"], "curve.n_waypoints=10000000"),
    (["simulator.dt=1e300"], "simulator.dt"),
    (["simulator.n_sub=100000000"], "simulator.n_sub"),
    (["task.max_steps=10000000000"], "task.max_steps"),
    (["eval.episodes=0"], "eval.episodes=0"),
    (["eval.workers=100000"], "eval.workers=100000"),
    (["+eval.foo=1"], "eval.foo"),
    (["+simulator.massive=2"], "simulator.massive"),
    (["flow.u_min=5", "flow.u_max=1"], "flow.u_min=5"),
    (["simulator.mu_kinetic=0.5"], "simulator.mu_kinetic=0.5"),
    (["mode=tran"], "mode='tran'"),
    (["controller=nope"], "controller=nope"),
    (["curve=file"], "curve.path"),
    (["curve=file", "curve.path=missing.csv"], "missing.csv"),
    (["curve=file", "curve.path=curves"], "'curves' is not allowed: it is a directory"),
    (["curve=file", "curve.path=letters.csv"], "letters.csv"),
    (["curve=file", "curve.path=three.csv"], "three.csv"),
    (["curve=file", "curve.path=two.csv"], "two.csv"),
    (["curve=file", "curve.path=far.csv", "curve.fit=2000"], "far.csv"),
    (["curve=clover", "curve.n_waypoints=141"], "curve.n_waypoints=141"),
    (["curve=square", "curve.n_waypoints=142"], "curve.n_waypoints=142"),
    (["controller.policy=nope.pt"], "nope.pt"),
    (["controller.policy=curves"], "'curves'"),
    (["controller.policy=notapolicy.pt"], "'notapolicy.pt' is not a policy file"),
    (["controller=resrl", "controller.alpha=0.3"], "controller.alpha=0.3"),
    (["controller.policy=bare/policy.pt"], "has no sidecar policy.json"),
    (["controller.policy=misshapen/policy.pt"], "size mismatch"),
    (["mode=train", "controller=pid"], "controller=pid"),
    (["mode=train", "train.validation.cells=[]"], "train.validation.cells"),
    (["mode=train", "train.validation.seed=3"], "train.validation.seed=3"),
    (["stress=latency_2", "stress.axis=bogus"], "stress.axis='bogus'"),
    (["logger=nope"], "logger=nope"),
    (["+logger.foo=1"], "logger.foo"),
    (["logger._target_=no_such_tracker.Logger"], "no_such_tracker"),
    # tasks that cannot be won trivially
    (["controller=pid", "task.reach_radius=1e6"], "task.reach_radius=1e+06"),
    (["controller=pid", "curve=circle", "curve.radius=1e-6"], "task.reach_radius=2"),
    (["controller=pid", "task.randomize=true", "task.scale_range=[1000,1000]"], "task.scale_range"),
    # a camera that cannot see the task
    (["sensing=nope"], "sensing=nope"),
    (["sensing=camera", "+sensing.foo=1"], "sensing.foo"),
    (["sensing=camera", "sensing.frame_rate=120"], "sensing.frame_rate=120"),
    (["sensing=camera", "sensing.locator=hough"], "sensing.locator='hough'"),
    (["sensing=camera", "sensing.microscope.width=300"], "sensing.microscope.width=300"),
    (["sensing=camera", "sensing.crop=12"], "sensing.crop=12"),
    (["sensing=camera", "sensing.frame_rate=24", "sensing.latency=90", "task.max_steps=200"], "sensing.latency=90"),
    (["sensing=camera", "sensing.latency=1.5"], "sensing.latency=1.5"),
    (["sensing.predict_drift=yes"], "sensing.predict_drift='yes'"),
    (["controller=mpc", "controller.delay_aware=maybe"], "controller.delay_aware=maybe"),
    (["sensing=camera", "sensing.microscope.bit_depth=10"], "sensing.microscope.bit_depth=10"),
    # unknown top-level keys
    (["+foo=1"], "foo is not allowed"),
    (["+evall.episodes=5"], "evall is not allowed"),
    # every input that allocates or loops is bounded
    (["controller=mpc", "controller.horizon=100000"], "controller.horizon=100000"),
    (["controller=mpc", "controller.path_points=1000000"], "controller.path_points=1000000"),
    (["controller=mpc", "controller.solver_max_iter=1000000000"], "controller.solver_max_iter=1000000000"),
    (["curve=rounded_polygon", "curve.sides=100000000"], "curve.sides=100000000"),
    (["curve=rose", "curve.petals=10000000"], "curve.petals=10000000"),
    (["mode=train", "train.randomize.latency_steps=[0,100000]"], "train.randomize.latency_steps"),
    (["task=stress_validation", "task.plant_ranges.latency_steps=[0,5000]"], "task.plant_ranges.latency_steps"),
    (["mode=train", "train.threads=100000"], "train.threads=100000"),
    (["eval.seed=2147483000", "eval.episodes=1000"], "eval.seed=2147483000"),
    # policy files whose contents are refused before they are used
    (["controller.policy=nanweights/policy.pt"], "not finite"),
    (["controller.policy=hugehidden/policy.pt"], "shape record"),
    (["controller.policy=listsidecar/policy.pt"], "is not a policy sidecar"),
    (["controller.policy=strgate/policy.pt"], "config.controller.gate='false'"),
    # paths that would escape the run directory
    (["hydra.run.dir="], "hydra.run.dir=''"),
    (["hydra.run.dir=."], "hydra.run.dir='.'"),
    (["logger.exp_name=../.."], "logger.exp_name='../..'"),
    (["experiment=main_table", "hydra.run.dir=elsewhere"], "hydra.sweep.dir"),
    # the nominal MPC of a residual comes with its group option, and must be the policy's
    (["controller.nominal=mpc_stress"], "controller/nominal=<option>"),
    (["controller/nominal=mpc_stress"], "trained on controller/nominal=mpc"),
    # a stress's label must stay true; refusals that name the key or the file
    (["stress=latency_1", "simulator.latency_steps=5"], "simulator.latency_steps=5 is not allowed with stress=latency_1"),
    (["controller=pid", "curve=file", "curve.path=/dev/zero"], "'/dev/zero' is not allowed: it is not a regular file"),
    (["controller=pid", "simulator.robot_radius=1000"], "simulator.robot_radius=1000"),
    (["hydra.run.dir=afile/run"], "hydra.run.dir='afile/run'"),
    (["hydra.run.dir=afile"], "it is a file"),
    (["-m", "controller=pid,mpc", "hydra.launcher.n_jobs=0"], "hydra.launcher.n_jobs=0"),
    (["controller=pid", "curve=file", "curve.path=structured.npy"], "structured.npy"),
]


def files(d: Path) -> None:
    (d / "curves").mkdir()
    (d / "letters.csv").write_text("x,y\n0,0\n1,a\n2,2\n")
    (d / "three.csv").write_text("0,0,0\n10,0,1\n10,10,2\n")
    (d / "two.csv").write_text("x,y\n0,0\n0,0\n")
    (d / "far.csv").write_text("x,y\n0,0\n100,0\n100,100\n")
    (d / "notapolicy.pt").write_text("not a policy")
    import shutil

    import torch

    from micropush.control.policy_file import resolve_policy

    shipped = resolve_policy("resrl_clover_a015_s0")
    (d / "bare").mkdir()
    shutil.copy(shipped, d / "bare" / "policy.pt")  # the weights without their sidecar
    (d / "misshapen").mkdir()
    blob = torch.load(shipped, weights_only=True)
    blob["hidden"] = [128, 128]  # a shape record its weights do not have
    torch.save(blob, d / "misshapen" / "policy.pt")
    shutil.copy(shipped.with_suffix(".json"), d / "misshapen" / "policy.json")
    (d / "tiny.csv").write_text("x,y\n0,0\n1e-300,0\n1e-300,1e-300\n")
    (d / "afile").write_text("not a directory")
    import numpy as np

    np.save(d / "structured.npy", np.zeros(4, dtype=[("x", "f8"), ("y", "f8")]))
    sidecar = json.loads(shipped.with_suffix(".json").read_text())
    for name, edit in (("nanweights", "weights"), ("hugehidden", "hidden"), ("listsidecar", "list"), ("strgate", "gate")):
        (d / name).mkdir()
        blob = torch.load(shipped, weights_only=True)
        side = json.loads(json.dumps(sidecar))
        if edit == "weights":
            first = next(k for k in blob["state_dict"] if k.endswith("weight"))
            blob["state_dict"][first][0, 0] = float("nan")
        elif edit == "hidden":
            blob["hidden"] = [4096] * 8  # a record that would allocate over 100M weights
        elif edit == "list":
            side = [side]
        else:
            side["config"]["controller"]["gate"] = "false"
        torch.save(blob, d / name / "policy.pt")
        (d / name / "policy.json").write_text(json.dumps(side))


def refuse(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "micropush.run", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env=env)


def refuse_all(cases: list[list[str]], cwd: Path) -> list[subprocess.CompletedProcess]:
    """Each command line as `python -m micropush.run` runs it, forked from one interpreter that
    imported the project once (tests/forked_cli.py): the same code path, argv, cwd and exit status,
    without a Python start-up per line."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, str(ROOT / "tests" / "forked_cli.py"), "micropush.run"], cwd=cwd, env=env,
                       input=json.dumps([{"args": args, "cwd": str(cwd)} for args in cases]), capture_output=True,
                       text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    return [subprocess.CompletedProcess(args, r["returncode"], r["stdout"], r["stderr"])
            for args, r in zip(cases, json.loads(p.stdout))]


def test_each_bad_input_gets_one_line_naming_it_and_writes_nothing(tmp_path):
    files(tmp_path)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    # three through a Python of their own, the rest forked from one that imported the project once
    with ThreadPoolExecutor(2) as pool:
        own = list(pool.map(lambda case: refuse(case[0], tmp_path), BAD[:3]))
    results = own + refuse_all([args for args, _ in BAD[3:]], tmp_path)
    for (args, named), p in zip(BAD, results, strict=True):
        lines = [line for line in p.stderr.splitlines() if line.strip()]
        assert p.returncode != 0, (args, p.stdout[-500:])
        assert len(lines) == 1 and lines[0].startswith("micropush: error: "), (args, p.stderr[-2000:])
        assert named in lines[0], (args, lines[0])
    # nothing written: no run directory, no runs/, no outputs, no error.txt
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
