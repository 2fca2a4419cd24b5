# SAC for the residual policy: the paper's protocol [paper] (Tab. III).
defaults:
  - /schema/train/default@_here_
  - _self_

total_steps: 500000       # environment steps
learning_starts: 5000     # no updates before this step; its actions are ...
warmup: uniform           # ... uniform random residuals (the paper), or base: the MPC alone, residual 0 (DAWN's data-anchored warm-up, arXiv 2602.10539)
batch_size: 256
buffer_size: 100000
gamma: 0.99
tau: 0.005                # target soft update
lr: 3.0e-4                # Adam, actor, critics and entropy coefficient
updates_per_step: 2       # gradient steps ...
update_every: 1           # ... every this many environment steps
hidden: [256, 256]        # MLP of actor and both critics
critic_layernorm: false   # true: a LayerNorm before each hidden ReLU of the critics (DAWN's critic normalisation)
validation:               # the policy paired against the MPC alone on fixed conditions (micropush.learn.validation)
  every: 25000            # env steps; each validation also keeps the policy in dir/snapshots/
  seed: 1000              # the episodes' seeds start here (never the test seeds 0-19) ...
  episodes: 12            # ... the same seeds in every cell
  n_resamples: 2000       # of the bootstrap intervals
  cells:                  # at the paper's flow success saturates: the paired CTE and time see learning
    - {curve: clover, flow_scale: 1.0}
    - {curve: square, flow_scale: 1.0}
checkpoint_every: 5000    # everything a resume needs, atomically
reward_norm: true         # scale rewards by the running return std (training only)
loss: fused               # fused: SACLoss's losses on plain tensors (same numbers, about 1.25x the loop's steps/s here); torchrl: SACLoss itself
precision: fp32           # bf16: the fused loss's hidden-to-hidden products in bfloat16 (opt-in, faster; see fused_loss.py)
threads: 1                # torch threads
seed: 0                   # the training seed
resume: false             # true: continue from dir/checkpoint
progress: true            # tqdm bar with steps/s and the latest eval (where stderr is a terminal)
final_eval: false         # after training, evaluate the policy on eval.episodes seeds (episodes.csv)
randomize:                # plant ranges drawn at each training reset (never at evaluation); these leave it as configured
  flow_scale: [1.0, 1.0]  # flow.scale ~ U[low, high]
  latency_steps: [0, 0]   # simulator.latency_steps, an integer in [low, high]
  gain_factor: [1.0, 1.0] # simulator.gain_factor ~ U[low, high]
dir: runs/train/${training_name:${curve_label:${hydra:runtime.choices.curve},${oc.select:curve.path,null}},${oc.select:controller.alpha,null},${hydra:runtime.choices.train},${train.seed}}
