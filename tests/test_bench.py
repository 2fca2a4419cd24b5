"""Every benchmark of `make bench` runs: each script in its short mode (MICROPUSH_BENCH_SHORT=1, a
few frames or steps), so that a documented command that breaks is a failing test. Its numbers are
not asserted: speed is measured by `make bench`, never by a timed test."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS = sorted((ROOT / "bench").glob("*.py"))


def test_make_bench_runs_every_script_of_bench():
    makefile = (ROOT / "Makefile").read_text()
    bench = makefile.split("\nbench:", 1)[1].split("\n\n", 1)[0]
    assert SCRIPTS and all(f"bench/{s.name}" in bench for s in SCRIPTS)


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_every_benchmark_runs_in_its_short_mode(script):
    env = {**os.environ, "MICROPUSH_BENCH_SHORT": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
    assert r.returncode == 0, (r.stdout[-1000:], r.stderr[-2000:])
    assert "baseline" in r.stdout.lower() or " x " in r.stdout or "noop" in r.stdout, r.stdout[-1000:]
