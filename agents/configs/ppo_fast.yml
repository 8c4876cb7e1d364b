# configs/ppo.yml for 500 k steps instead of 2 M (same hyperparameters; its learning rate and clip
# range are constant, so the first 500 k steps train as those of configs/ppo.yml do): PPO to the
# 93 % target in well under 3 minutes on 2 cores.
# Command: rover-soil train --algo ppo --config ppo_fast --seed S --out DIR --no-progress
# (default EvalCallback: every 20,000 steps, 50 episodes of the training distribution).
# Measured 2026-12-18 with scripts/timed_run.sh on this project's 2-core machine (load average
# 0.7-1.0 at the start; the runs passed --timesteps 500000 to the 1 M version of this file):
#   seed 0: eval curve 93 % at 28 s (159,744 steps), run 74.5 s, held-out 93.5 %
#   seed 1: eval curve 93 % at 28 s (139,776 steps), run 78.2 s, held-out 94.0 %
#   seed 2: eval curve 93 % at 39 s (219,648 steps), run 85.0 s, held-out 94.0 %
# (held-out: rover-soil evaluate --controllers ppo:DIR --suspension damped, 200 scenarios, seed
# 2024; 94.0 % is the oracle's ceiling). With 1 M steps (under load 1-3): runs of 179-223 s,
# held-out 94.0 % on seeds 0-2.
RoverSoilDrop-v0:
  n_envs: 64
  n_timesteps: !!float 5e5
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
