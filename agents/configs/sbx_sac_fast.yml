# SAC of SBX (JAX; pip install 'rover-soil-env[jax]'), the off-policy learner that reaches the 93 %
# held-out target in 3 minutes of wall time on 2 cores (issue 23). Hyperparameters of
# configs/sac_fast.yml (SB3's SAC) for 120 k steps, with the learning rate decayed linearly to 0,
# so that the final policy is the settled one.
# Command: rover-soil train --algo sbx-sac --config sbx_sac_fast --seed S --out DIR --no-progress
# Held-out check: rover-soil evaluate --controllers sbx-sac:DIR --suspension damped
# (200 scenarios, seed 2024). Measured figures: benchmarks/results.md, "Off-policy learners".
RoverSoilDrop-v0:
  n_envs: 8
  n_timesteps: !!float 1.2e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: lin_7.3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.99
  tau: 0.02
  train_freq: 1
  gradient_steps: 4
  learning_starts: 5000
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[128, 128])"
