# configs/ppo.yml on the undamped suspension with its actuator (damping_ratio 0): the policy
# shipped for the second evaluation setting (`rover-soil evaluate`, "damping 0 with the actuator").
RoverSoilDrop-v0:
  n_envs: 64
  n_timesteps: !!float 2e6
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
  env_kwargs: {damping_ratio: 0.0}
