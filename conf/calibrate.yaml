# python -m micropush.calibrate recordings=[a.parquet,b.parquet] fit=[gain_factor,tau_act] name=myrig
# Fits the plant (simulator.*) to recordings (docs/rig.md, Contract 1) and writes conf/simulator/<name>.yaml.
defaults:
  - simulator: default    # the nominal plant: where the search starts and what is not fitted
  - calibration: default  # bounds and search settings
  - _self_

recordings: ???           # recordings to fit (.parquet or .csv, each with its JSON sidecar)
heldout: []               # recordings to judge the fit on, never fitted (other curves, other seeds)
fit: [gain_factor, tau_act, latency_steps, mobility_ratio, flow_coupling_robot, flow_coupling_cell, mu_kinetic]
name: null                # write conf/simulator/<name>.yaml (and conf/flow/<name>.yaml if flow_scale is fitted)
overwrite: false          # replace an existing conf/simulator/<name>.yaml
conf_dir: null            # where simulator/<name>.yaml goes (null: the project's conf/; another: use it with hydra.searchpath=[file://DIR])
out: null                 # the report's directory (null: runs/calibrate/<time>-<pid>)
split: null               # a robot-only sweep: fit its even or odd steps (in frequency order) only, predict the others
