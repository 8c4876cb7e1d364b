# SAC on the native adapter with 8 envs (train_freq 1, gradient_steps 4): the config of the
# shipped SAC policy (damping 0.3). configs/sac.yml is the single-env original (250 k steps, 20 min).
RoverSoilDrop-v0:
  n_envs: 8
  n_timesteps: !!float 1e5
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
