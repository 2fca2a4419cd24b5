# ResRL-MPC [paper]: the nominal MPC plus a contact-gated residual, |du| <= alpha v_max per axis.
defaults:
  - /schema/controller/resrl@_here_
  - nominal: mpc           # the nominal MPC it corrects: conf/controller/nominal/ (mpc, mpc_stress), under controller.mpc
  - _self_

_target_: micropush.control.resrl.ResidualMPCController
alpha: 0.15                 # residual bound fraction [paper]; 0 reproduces the MPC exactly
policy: resrl_clover_a015_s0   # a shipped policy (micropush/policies/<name>) or a path to a policy.pt
gate: true                  # the contact gate I_ct [paper]; false: the ablation, the residual acts in every phase
observe_flow: false         # true: the policy also sees the measured centreline speed (17 inputs)
unrecorded_policy: false    # true: run a policy.pt that has no policy.json, with the alpha, gate and observe_flow given here
mpc:
  _partial_: true           # built by the residual controller with controller.model (the nominal model)
