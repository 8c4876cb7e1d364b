# The study behind the multi-seed table of docs/sweeps.md: `rover-soil sweep --config configs/sweep.yml`.
# PPO and SAC, 5 seeds each, on both suspension settings (damping_ratio 0.3, the default, and
# 0.0: undamped, the actuator alone): 20 trials of a few minutes each on this machine (2 cores:
# two trials at a time). Keys: docs/sweeps.md and agents/studies/config.py.
name: headline
seeds: 5
algorithms:
  ppo:
    config: ppo                 # configs/ppo.yml: 64 native envs x 64 steps, for 1 M steps (half the
    timesteps: 1000000          # shipped run's 2 M: PPO reaches 93 % at about 200 k; 2-5 min per trial)
    eval_freq: 100000
  sac:
    config: sac_native          # configs/sac_native.yml (the shipped SAC's config: 8 native envs, 4 gradient
    timesteps: 30000            # steps per env-step) for 30 k steps, about 150 s (the shipped SAC had 100 k)
    eval_freq: 5000
search_space:
  env_kwargs:
    damping_ratio: {grid: [0.3, 0.0]}
search: {algorithm: grid}
resources: {cpus_per_trial: 1}  # torch threads and the native VecEnv's threads follow it
failure: {max_failures: 2}
evaluation:
  episodes: 50                  # each intermediate evaluation (training distribution), reported to Tune
  scenarios: 200                # held-out scenarios after training (rover-soil evaluate defaults)
  seed: 2024
  baselines: [pump]             # classical controllers evaluated on the same scenarios
