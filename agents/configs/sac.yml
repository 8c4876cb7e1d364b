# RL Baselines3 Zoo format: works with `rover-soil train` and `python -m rl_zoo3.train`.
RoverSoilDrop-v0:
  n_envs: 1
  n_timesteps: !!float 2.5e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.99
  tau: 0.02
  train_freq: 4
  gradient_steps: 2
  learning_starts: 5000
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[128, 128])"
