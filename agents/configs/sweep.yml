# The study behind the README's multi-seed table: `rover-soil sweep --config configs/sweep.yml`.
# PPO and SAC, 5 seeds each, on both suspension settings (damping_ratio 0.3, the default, and
# 0.0: undamped, the actuator alone): 20 trials of a few minutes each on this machine (2 cores:
# two trials at a time). Keys: README "Sweeps" and agents/sweep_config.py.
name: headline
seeds: 5
algorithms:
  ppo:
    config: ppo                 # configs/ppo.yml: 64 native envs x 64 steps (about 155 s for 2 M steps)
    timesteps: 2000000
    eval_freq: 100000
  sac:
    config: sac                 # configs/sac.yml on 8 native envs, one env-step per update of 4 gradient
    timesteps: 30000            # steps (benchmarks/configs/sac_native8.yml): about 150 s for 30 k steps
    eval_freq: 5000
    hyperparameters: {n_envs: 8, train_freq: 1, gradient_steps: 4}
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
