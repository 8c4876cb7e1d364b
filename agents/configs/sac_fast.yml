# configs/sac_native.yml for 30 k steps instead of 100 k (the study's SAC budget): the shortest
# SAC run measured. It does NOT meet the 3-minute target on this machine (issue 11).
# Command: rover-soil train --algo sac --config sac_fast --seed S --out DIR --eval-freq 5000 --no-progress
# Measured 2026-12-18 on 2 shared cores (load average 1.2-2.5 at the start):
#   seed 0: 93 % on the eval curve at 269 s (30,000 steps), run 273 s, held-out 93.0 %
#   seed 1: 93 % on the eval curve at 238 s (25,000 steps), run 290 s, held-out 90.5 %
#   seed 2: 93 % on the eval curve at 184 s (25,000 steps), run 235 s, held-out 92.0 %
# (held-out: rover-soil evaluate --controllers sac:DIR --suspension damped, 200 scenarios,
# seed 2024). Time goes into the 15,000 gradient steps (about 16 ms each at batch 256, one
# torch thread, on a quiet machine).
RoverSoilDrop-v0:
  n_envs: 8
  n_timesteps: !!float 3e4
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.99
  tau: 0.02
  train_freq: 1
  gradient_steps: 4
  learning_starts: 5000
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[128, 128])"
