# configs/sac_native.yml on the undamped suspension with its actuator (damping_ratio 0): the
# policy shipped for the second evaluation setting ("damping 0 with the actuator").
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
  env_kwargs: {damping_ratio: 0.0}
