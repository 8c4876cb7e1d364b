algo: ppo
config_file: /tmp/energy/ppo_e25_r20_sde_4m.yml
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
  n_envs: 64
  n_timesteps: 4000000.0
  policy: MlpPolicy
  normalize: true
  n_steps: 64
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: 8
  learning_rate: 0.0003
  clip_range: 0.2
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.0)
  env_kwargs:
    reward_energy: 0.25
    reward_success: 20.0
n_envs: 64
env_kwargs:
  reward_energy: 0.25
  reward_success: 20.0
normalize:
  norm_obs: true
  norm_reward: true
wrappers:
  env_wrapper: []
  vec_env_wrapper: []
  frame_stack: null
seed: 0
total_timesteps: 4001792
history:
- timesteps: 4000000
  seed: 0
  wall_time_s: 498.2
  resumed: false
  state: completed
eval_freq: 20000
eval_episodes: 50
vec_env: native
