# python -m micropush.serve: the controller on the wire (docs/rig.md, Contract 2)
defaults:
  - /schema/serve/default@_here_
  - _self_

bind: tcp://127.0.0.1:5555  # loopback; another address needs keys; ipc://NAME: a socket file in the run directory
keys: null                  # CurveZMQ keys and the clients allowed: a directory made by python -m micropush.serve keys DIR
budget_ms: null             # compute budget per request, ms (null: the frame interval); the MPC's solve is bounded by it
max_bytes: 65536            # a larger request gets an error reply
max_skip: 60                # a step more frames than this after the last one gets an error reply
claim_after_s: 30.0         # an episode without a step for this long may be replaced by another client's reset
record: null                # the served episodes' recordings (null: runs/serve/<time>-<pid>)
