# configs/ppo.yml on the impulse contact model (`contact_model: impulse`): the policy of the
# contact-model cross-evaluation in docs/physics.md (trained on one model, evaluated on the other).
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
  env_kwargs: {contact_model: impulse}
