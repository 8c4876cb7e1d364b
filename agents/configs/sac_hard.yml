# SAC on the hard tier RoverSoilDropHard-v0 (issue 22): configs/sac_native.yml's hyperparameters
# (8 native envs, 4 gradient steps per env step) on the tier's native batch. The study
# configs/sweep_hard.yml trains it for 50 k steps, 5 seeds.
# Command: rover-soil train --algo sac --config sac_hard --seed S --out DIR --no-progress
RoverSoilDropHard-v0:
  n_envs: 8
  n_timesteps: !!float 4e4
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
