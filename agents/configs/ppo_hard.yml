# PPO on the hard tier RoverSoilDropHard-v0 (issue 22): configs/ppo_fast.yml's hyperparameters on
# the tier's native batch (a rover, an actuator, gravity and soil drawn per episode, noisy
# sensors), for 1 M steps. The study configs/sweep_hard.yml trains it with frame_stack 1 (no
# memory) and 4 (the last four observations: a learner that can infer the soil and the rover
# from the first contact), 5 seeds each.
# Command: rover-soil train --algo ppo --config ppo_hard --seed S --out DIR --no-progress
RoverSoilDropHard-v0:
  n_envs: 64
  n_timesteps: !!float 1e6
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
