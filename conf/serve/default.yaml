# python -m micropush.serve: the controller on the wire (docs/rig.md, Contract 2)
defaults:
  - /schema/serve/default@_here_
  - _self_

bind: tcp://127.0.0.1:5555  # loopback; another address needs keys (or insecure=true)
keys: null                  # CurveZMQ keys: a directory made by python -m micropush.serve keys DIR
insecure: false             # listen beyond loopback without keys (a lab's closed network only)
budget_ms: null             # compute budget per request, ms (null: the frame interval); the MPC's solve is bounded by it
max_bytes: 65536            # a larger request gets an error reply
record: null                # the served episodes' recordings (null: runs/serve/<time>-<pid>)
