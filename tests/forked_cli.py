"""Run an entry point's command line many times from one interpreter that has imported it once.

`python -m micropush.run ARGS` spends most of a refused run starting Python and importing torch,
cvxpy and pandas. For a table of many refused command lines the parent here imports those once,
then forks a child per command line, which runs the module as `python -m` does
(`runpy.run_module(..., run_name="__main__")`: the same argv, working directory and exit status).

    python tests/forked_cli.py MODULE < cases.json > results.json

cases: [{"args": [...], "cwd": "..."}]; results: [{"returncode", "stdout", "stderr"}], in order.
"""

from __future__ import annotations

import json
import os
import runpy
import sys
import tempfile


def run_forked(module: str, args: list[str], cwd: str) -> dict:
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        pid = os.fork()
        if pid == 0:  # the child: what `python -m module args` would be, from here on
            code = 1
            try:
                os.chdir(cwd)
                os.dup2(out.fileno(), 1)
                os.dup2(err.fileno(), 2)
                sys.argv = [module, *args]
                runpy.run_module(module, run_name="__main__", alter_sys=True)
                code = 0
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
                if not isinstance(e.code, (int, type(None))):
                    print(e.code, file=sys.stderr)
            except BaseException:  # noqa: BLE001 - reported as Python would, exit 1
                import traceback

                traceback.print_exc()
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(code)
        _, status = os.waitpid(pid, 0)
        out.seek(0)
        err.seek(0)
        return {"returncode": os.waitstatus_to_exitcode(status), "stdout": out.read().decode(errors="replace"),
                "stderr": err.read().decode(errors="replace")}


def main() -> None:
    module = sys.argv[1]
    # what the refused runs reach, imported once before the first fork
    import cvxpy  # noqa: F401
    import pandas  # noqa: F401
    import torch  # noqa: F401

    import micropush.build  # noqa: F401
    import micropush.config  # noqa: F401
    import micropush.jobs.eval  # noqa: F401

    cases = json.load(sys.stdin)
    json.dump([run_forked(module, c["args"], c["cwd"]) for c in cases], sys.stdout)


if __name__ == "__main__":
    main()
