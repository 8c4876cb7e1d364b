# configs/ppo.yml for 1 M steps instead of 2 M (same hyperparameters; its learning rate and clip
# range are constant, so the first 1 M steps train as those of configs/ppo.yml do).
# Command: rover-soil train --algo ppo --config ppo_fast --seed S --out DIR --no-progress
# (default EvalCallback: every 20,000 steps, 50 training-distribution episodes). Measured
# 2026-12-18 on 2 shared cores (load average 1.0-3.1 at the start):
#   seed 0: 93 % on the eval curve at 50 s (159,744 steps), run 223 s, held-out 94.0 %
#   seed 1: 93 % on the eval curve at 31 s (139,776 steps), run 179 s, held-out 94.0 %
#   seed 2: 93 % on the eval curve at 50 s (219,648 steps), run 190 s, held-out 94.0 %
# (held-out: rover-soil evaluate --controllers ppo:DIR --suspension damped, 200 scenarios,
# seed 2024; 94.0 % is the oracle's ceiling).
RoverSoilDrop-v0:
  n_envs: 64
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-0.5)"
