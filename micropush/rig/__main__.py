"""python -m micropush.rig [rig.server=tcp://127.0.0.1:5555] [rig.lockstep=true | --lockstep] [run overrides]

The rig emulator (`micropush.rig.emulator`): compose it with the same overrides as the server
(controller=..., curve=..., sensing=..., eval.episodes=...); rig.* sets the emulator itself.
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in argv):
        from micropush.rig import emulator

        print(__doc__)
        print(emulator.__doc__)
        return 0
    argv = ["rig.lockstep=true" if a == "--lockstep" else a for a in argv]
    from micropush.rig.client import ServerError
    from micropush.rig.emulator import EmulatorError, emulate
    from micropush.rig.entry import ServeError, compose

    try:
        cfg, choices = compose(argv, "rig")
        emulate(cfg, choices)
    except (ServeError, EmulatorError, ServerError) as e:
        print(f"micropush: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
