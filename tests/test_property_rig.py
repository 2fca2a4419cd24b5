"""A property of the rig-side entry points (Hypothesis), as tests/test_property.py has for the run
config: random messages to the served controller (types, sizes, times, NaN and inf, any order),
random options and edited files for `micropush.magscope`, `micropush.track` and a robot-only
`micropush.calibrate`, each ending in a truthful result (finite commands; a written file that
reads back) or a one-line refusal that names the key, the file or the field, within a time limit.
The default run tries a short budget; `make test-slow` a long one, each command under a memory
cap."""

from __future__ import annotations

import json
import math
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from micropush.rig import protocol, recording

ROOT = Path(__file__).resolve().parent.parent
IDLE = ROOT / "tests" / "data" / "magscope" / "idle_action_data.xlsx"
WEIRD = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0, -1, 1e-300, 1e7, "x", None, [],
                                   [1.0], [1.0, 2.0, 3.0], {"a": 1}, True, "", "a" * 5000]),
                  st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**19, 10**19))


# --------------------------------------------------------------------------- the server's messages
@pytest.fixture(scope="module")
def served():
    from micropush.rig.entry import compose
    from micropush.serve import build

    out = {}
    for name, extra in (("state", []), ("camera", ["sensing=camera"])):
        cfg, choices = compose(["controller=pid", "curve=circle", *extra], "serve")
        out[name] = (build(cfg, choices, None), int(cfg.serve.max_bytes))
    return out


def valid_step(seq: int, t: float) -> dict:
    return {"v": protocol.VERSION, "type": "step", "seq": seq, "t": t, "robot": [-60.0, 0.0], "cell": [-43.0, 0.0]}


@st.composite
def message(draw):
    kind = draw(st.sampled_from(["reset", "step", "info", "raw", "bent"]))
    if kind == "raw":
        return draw(st.binary(max_size=300))
    msg = {"v": protocol.VERSION, "type": kind if kind != "bent" else "step"}
    if kind == "reset":
        msg["seed"] = draw(st.one_of(st.integers(0, 2**32), WEIRD))
    if kind in ("step", "bent"):
        msg.update(valid_step(draw(st.integers(0, 10**6)), draw(st.floats(0, 100))))
    if kind == "bent":  # one or two fields replaced by something else, or removed
        for key in draw(st.lists(st.sampled_from(["v", "type", "seq", "t", "robot", "cell", "token", "flow_speed",
                                                  "robot_ok", "cell_ok", "waypoint", "extra"]), min_size=1, max_size=2)):
            if draw(st.booleans()):
                msg[key] = draw(WEIRD)
            else:
                msg.pop(key, None)
    if draw(st.booleans()):  # JSON is accepted with the same fields (docs/rig.md)
        return json.dumps(msg, default=str).encode()
    return msgpack.packb(msg, use_bin_type=True, default=str)


def check_reply(raw: bytes) -> dict:
    reply = protocol.decode(raw)[0]  # a reply in the format of its request (msgpack or JSON)
    assert isinstance(reply, dict) and reply.get("v") == protocol.VERSION, reply
    if "error" in reply:
        assert isinstance(reply["error"], str) and "\n" not in reply["error"] and len(reply["error"]) < 600, reply
        assert reply.get("code") != "internal", reply  # the server failing is a bug, not a refusal
    elif "u" in reply:
        assert all(math.isfinite(x) for x in (*reply["u"], reply["heading"], reply["freq"])), reply
    return reply


def walk_server(served, sensing: str, msgs: list, owner_steps: int) -> None:
    from micropush.serve import respond

    srv, max_bytes = served[sensing]
    token = check_reply(respond(srv, [protocol.encode({"v": protocol.VERSION, "type": "reset", "seed": 1,
                                                       **({"token": srv.token} if srv.token else {})})], max_bytes))
    token = token.get("token")
    for k, m in enumerate(msgs):
        data = m
        if token and k < owner_steps:  # the owner's own steps interleaved: its episode goes on
            check_reply(respond(srv, [protocol.encode({**valid_step(k, k / 60), "token": token})], max_bytes))
        t0 = time.monotonic()
        check_reply(respond(srv, [data], max_bytes))
        assert time.monotonic() - t0 < 5.0, "a message took more than 5 s"  # bounded work per message


def budget(short: int, long: int) -> list:
    """The examples a walk tries: a short, repeatable budget in `make test`, a long one in `make test-slow`."""
    return [pytest.param(short, id="short"), pytest.param(long, id="long", marks=pytest.mark.slow)]


def explore(n: int, strategy, check) -> None:
    """`check(example)` on n examples of `strategy` (repeatable where the budget is the short one)."""
    settings(max_examples=n, deadline=None, derandomize=n <= 20, database=None,
             suppress_health_check=[HealthCheck.too_slow])(given(strategy)(check))()


@pytest.mark.parametrize("n", budget(15, 300))
def test_any_messages_get_a_truthful_reply_or_a_one_line_error(served, n):
    case = st.tuples(st.lists(message(), min_size=1, max_size=12 if n <= 20 else 40), st.sampled_from(["state", "camera"]),
                     st.integers(0, 5 if n <= 20 else 20))
    explore(n, case, lambda c: walk_server(served, c[1], c[0], c[2]))


# --------------------------------------------------------------------------- the CLIs
def cap_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))  # 6 GiB: torch's and cvxpy's imports fit


def cli(args: list[str], cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout,
                          preexec_fn=cap_memory)


def truthful(r: subprocess.CompletedProcess, out: Path, names: list[str]) -> None:
    """rc 0 and a recording that reads back with finite detected positions, or rc 2, one line
    naming one of `names`, and nothing written."""
    if r.returncode == 0:
        df, _ = recording.read(out)
        assert len(df) and np.isfinite(df.t).all()
        return
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2 and len(lines) == 1, (r.returncode, r.stderr[-2000:])
    assert any(n in lines[0] for n in names), lines[0]
    assert not out.exists() and not recording.sidecar(out).exists()


NUMBERS = st.one_of(st.sampled_from(["nan", "inf", "-inf", "1e308", "-1", "0", "1e-300", "0.001", "1e9"]),
                    st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6).map(repr))
MAGSCOPE_OPTIONS = ("--um-per-px", "--px-size", "--fps", "--robot", "--cell")


@st.composite
def magscope_case(draw):
    opts = draw(st.lists(st.sampled_from(MAGSCOPE_OPTIONS), max_size=2, unique=True))
    args = []
    for o in opts:  # --opt=value: how a value in scientific notation with a minus reaches argparse
        value = draw(NUMBERS) if o not in ("--robot", "--cell") else str(draw(st.integers(-5, 2000)))
        args.append(f"{o}={value}")
    edit = draw(st.one_of(st.none(), st.tuples(st.sampled_from(["Robot 1", "Magnetic Field Actions"]),
                                                st.integers(1, 13), st.integers(2, 221),
                                                st.one_of(st.sampled_from(["abc", "", "=A2", 1e308, -1e308]),
                                                          st.floats(allow_nan=False, allow_infinity=False)))))
    return args, edit


def walk_magscope(tmp: Path, args: list[str], edit) -> None:
    from openpyxl import load_workbook

    wb = tmp / "w.xlsx"
    shutil.copy(IDLE, wb)
    if edit is not None:
        sheet, col, row, value = edit
        book = load_workbook(wb)
        book[sheet].cell(row, col).value = value
        book.save(wb)
    out = tmp / "r.parquet"
    r = cli(["-m", "micropush.magscope", "import", str(wb), "-o", str(out), *args], ROOT, 120)
    truthful(r, out, ["--", "workbook", "sheet"])


@pytest.mark.parametrize("n", budget(6, 80))
def test_magscope_on_random_options_and_cells(tmp_path_factory, n):
    explore(n, magscope_case(), lambda c: walk_magscope(tmp_path_factory.mktemp("ms"), *c))


TRACK_OPTIONS = ("--px-size", "--fps", "--robot-radius", "--cell-radius", "--crop", "--exposure", "--robot-depth",
                 "--cell-depth")


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    import cv2

    from micropush.config import make

    d = tmp_path_factory.mktemp("frames")
    ms = make("sensing", "camera").microscope
    ms.reset(np.random.default_rng(0))
    for k in range(3):
        scene = {"robot": [(-20.0 + k, 0.0)], "cell": [(0.0 + k, 0.0)], "robot_radius": 7.0, "cell_radius": 10.0}
        cv2.imwrite(str(d / f"f{k}.png"), ms.render(scene, ms.frame_params(k / 24)))
    return d


def settings_of(names: tuple[str, ...], value) -> st.SearchStrategy:
    """One or two of `names`, each as NAME=VALUE with `value(name)` its strategy."""
    return st.lists(st.sampled_from(names), min_size=1, max_size=2, unique=True).flatmap(
        lambda keys: st.tuples(*(value(k).map(lambda v, k=k: f"{k}={v}") for k in keys)).map(list))


def track_case() -> st.SearchStrategy:
    return settings_of(TRACK_OPTIONS, lambda o: st.integers(-5, 5000).map(str) if o == "--crop" else NUMBERS)


def walk_track(frames: Path, tmp: Path, args: list[str]) -> None:
    out = tmp / "t.parquet"
    r = cli(["-m", "micropush.track", str(frames), "-o", str(out), *args], ROOT, 120)
    truthful(r, out, ["--", "FRAMES", "frame"])


@pytest.mark.parametrize("n", budget(5, 60))
def test_track_on_random_options(frames, tmp_path_factory, n):
    explore(n, track_case(), lambda args: walk_track(frames, tmp_path_factory.mktemp("tr"), args))


CALIBRATE_KEYS = ("calibration.actuation.tau_points", "calibration.actuation.trim_s", "calibration.actuation.min_step_s",
                  "calibration.actuation.stuck_factor", "calibration.search.bootstrap", "calibration.search.seed",
                  "calibration.bounds.tau_act", "calibration.actuation.latency_frames", "split")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    from test_actuation import simulated_sweep

    path = tmp_path_factory.mktemp("sweep") / "sweep.parquet"
    simulated_sweep(path)
    return path


def calibrate_value(key: str) -> st.SearchStrategy:
    if key in ("calibration.bounds.tau_act", "calibration.actuation.latency_frames"):
        return st.tuples(NUMBERS, NUMBERS).map(lambda p: f"[{p[0]},{p[1]}]")
    if key == "split":
        return st.sampled_from(["even", "odd", "null", "third", "1"])
    return st.one_of(NUMBERS, st.integers(-5, 10**7).map(str))


def calibrate_case() -> st.SearchStrategy:
    return settings_of(CALIBRATE_KEYS, calibrate_value)


def walk_calibrate(sweep: Path, tmp: Path, overrides: list[str]) -> None:
    r = cli(["-m", "micropush.calibrate", f"recordings=[{sweep}]", f"out={tmp / 'cal'}", *overrides], ROOT, 300)
    if r.returncode == 0:
        rep = json.loads((tmp / "cal" / "calibration.json").read_text())
        assert all(math.isfinite(v) for v in rep["values"].values())
        assert np.all(np.diff(rep["speed_map"]["speed_px_s"]) >= 0)
        return
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stderr[-2000:]
    assert any(k.split("=")[0] in lines[0] for k in overrides) or "is not allowed" in lines[0], lines[0]
    assert not (tmp / "cal").exists()


@pytest.mark.parametrize("n", budget(4, 50))
def test_a_robot_only_calibration_on_random_settings(sweep, tmp_path_factory, n):
    explore(n, calibrate_case(), lambda o: walk_calibrate(sweep, tmp_path_factory.mktemp("cal"), o))
