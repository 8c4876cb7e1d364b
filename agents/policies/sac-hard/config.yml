algo: sac
env_id: RoverSoilDropHard-v0
config_file: /work/studies/hard/configs/sac_s3_b0949_00015.yml
observation_spec:
  env_id: RoverSoilDrop-v0
  version: 1
  names:
  - stroke
  - stroke_rate
  - body_velocity
  - body_acceleration
  - wheel_depth
  - contact
  - last_action
hyperparameters:
  n_envs: 8
  n_timesteps: 50000
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': False}'
  learning_rate: 0.00073
  buffer_size: 300000
  batch_size: 256
  gamma: 0.99
  tau: 0.02
  train_freq: 1
  gradient_steps: 4
  learning_starts: 5000
  ent_coef: auto
  policy_kwargs: dict(net_arch=[128, 128])
n_envs: 8
env_kwargs: {}
normalize:
  norm_obs: true
  norm_reward: false
wrappers:
  env_wrapper: []
  vec_env_wrapper: []
  frame_stack: null
seed: 3
total_timesteps: 50000
history:
- timesteps: 50000
  seed: 3
  wall_time_s: 236.3
  resumed: false
  state: completed
eval_freq: 10000
eval_episodes: 50
vec_env: native
