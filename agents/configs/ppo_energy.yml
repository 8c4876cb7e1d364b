# The energy-aware PPO (issue 22): configs/ppo_fast.yml with gSDE exploration, a lower initial
# action noise, 4 M steps, and a training reward that prices energy 25 times the default
# (reward_energy 0.25 per J) and doubles the success bonus (20), which wins back the escapes the
# energy price would lose. The evaluation always scores on the default reward: SWE and success of
# `rover-soil evaluate --controllers ppo:DIR --suspension damped` (200 scenarios, seed 2024):
#   seed 0: success 93.0 %, SWE 0.564 [0.520, 0.603], SWC 0.919, median energy 9.4 J (509 s wall)
#   seed 1: success 93.5 %, SWE 0.532 [0.493, 0.570], SWC 0.915 (579 s)
#   seed 2: success 93.0 %, SWE 0.638 [0.594, 0.682], SWC 0.934 (298 s)
# (the shipped PPO: 94.0 %, SWE 0.262, SWC 0.805, median energy 26 J; wall times at a load
# average of 3-5 on 2 cores). Seed 0 ships as agents/policies/ppo-energy (`ppo-energy` in the
# evaluation), chosen before the held-out results were seen (the first seed).
# Command: rover-soil train --algo ppo --config ppo_energy --seed S --out DIR --no-progress
RoverSoilDrop-v0:
  n_envs: 64
  n_timesteps: !!float 4e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 1024
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: 8
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.0)"
  env_kwargs:
    reward_energy: 0.25
    reward_success: 20.0
