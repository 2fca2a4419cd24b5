# python -m micropush.rig: the simulator as a rig, calling a served controller every frame
defaults:
  - /schema/rig/default@_here_
  - _self_

server: tcp://127.0.0.1:5555  # the server's address (serve.bind)
lockstep: false               # true: no clock, wait for each reply (equals the in-process task.judge=seen run)
keys: null                    # CurveZMQ: a directory with server.key and client.key_secret
deadline_ms: null             # a reply later than this after the frame is late (null: the frame interval)
zero_after: 6                 # after this many late frames in a row the field is zeroed (before: the last command held)
timeout_s: 10.0               # lockstep: a reply not in after this long is an error
out: null                     # the run directory (null: runs/rig/<time>-<pid>)
resume: false                 # true: finish the interrupted run in rig.out (its finished episodes kept)
