# configs/ppo_fast.yml on 500 training levels (Procgen's num_levels): every reset plays one of
# the scenarios 0-499 of the level stream (env argument levels), so the generalisation split
# (python -m agents.evaluation.generalisation) can measure what training on a finite set costs.
# Command: rover-soil train --algo ppo --config ppo_levels --seed S --out DIR --no-progress
RoverSoilDrop-v0:
  n_envs: 64
  n_timesteps: !!float 5e5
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
  env_kwargs: {levels: 500}
