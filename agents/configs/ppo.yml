# RL Baselines3 Zoo format: works with `rover-soil train` and `python -m rl_zoo3.train`.
# Tuned for throughput on the native batched VecEnv (`rover-soil train --vec-env native`, the
# default): 64 envs x 64 steps per rollout, minibatches of 1024; torch runs on one thread
# (`--torch-threads 1`, the default: a second thread did not speed up these small networks).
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
