# RecurrentPPO (sb3-contrib, an LSTM policy) on the hard tier RoverSoilDropHard-v0 (issue 22): a
# learner with memory of the whole episode, which can infer the hidden soil and rover from the
# first contact. configs/ppo_hard.yml's rollout (64 native envs x 64 steps) and optimiser, with
# minibatches of 2,048 instead of 1,024 (sb3-contrib steps the LSTM through each sequence in a
# Python loop, per minibatch: 830 against 370 us per env-step, measured on 2 busy cores), and an
# LSTM of 64 units in front of each of the actor's and the critic's 64-unit layer.
# Command: rover-soil train --algo recurrent-ppo --config recurrent_ppo_hard --seed S --out DIR --no-progress
RoverSoilDropHard-v0:
  n_envs: 64
  n_timesteps: !!float 1e6
  policy: 'MlpLstmPolicy'
  normalize: true
  n_steps: 64
  batch_size: 2048
  gamma: 0.99
  gae_lambda: 0.95
  n_epochs: 10
  ent_coef: 0.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64], vf=[64]), lstm_hidden_size=64, log_std_init=-0.5)"
