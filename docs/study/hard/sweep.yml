# The hard-tier study of issue 22 (docs/sweeps.md "Hard tier"): `rover-soil sweep --config configs/sweep_hard.yml`.
# Four learners on RoverSoilDropHard-v0, 5 seeds each: PPO without memory (frame_stack 1), PPO
# with the last four observations stacked (frame_stack 4: 80 ms of memory, the first contact's
# deceleration), RecurrentPPO (an LSTM: memory of the whole episode) and SAC. 20 trials of 1-10
# minutes on this machine (2 cores: two at a time). Selection uses only the training
# distribution's evaluations; the held-out set is the tier's shipped one (200 scenarios, seed
# 2024), on which the oracle's labels ship.
name: hard
seeds: 5
algorithms:
  ppo:
    config: ppo_hard            # configs/ppo_hard.yml: 64 native envs x 64 steps
    timesteps: 1000000
    eval_freq: 100000
  recurrent-ppo:
    config: recurrent_ppo_hard  # configs/recurrent_ppo_hard.yml: ppo_hard's rollout with an LSTM policy
    timesteps: 1000000
    eval_freq: 100000
  sac:
    config: sac_hard            # configs/sac_hard.yml: 8 native envs, 4 gradient steps per env step
    timesteps: 50000
    eval_freq: 10000
search_space:
  hyperparameters:
    ppo:
      frame_stack: {grid: [1, 4]}
search: {algorithm: grid}
resources: {cpus_per_trial: 1}
failure: {max_failures: 2}
evaluation:
  episodes: 50
  scenarios: 200
  seed: 2024
  baselines: [pump, capacity-pump, passive-undamped]
