# Short PPO run of the 0.2.0 settings (8 envs) for the native vs subproc learning-curve comparison.
RoverSoilDrop-v0:
  n_envs: 8
  n_timesteps: !!float 2.0e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 256
  batch_size: 512
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-0.5)"
