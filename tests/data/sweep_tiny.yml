# Tests only: two PPO trials (seeds 0 and 1) of 2,048 timesteps, small evaluations.
name: tiny
seeds: 2
algorithms:
  ppo:
    config: ppo
    timesteps: 2048
    eval_freq: 1024
    hyperparameters: {n_envs: 8, n_steps: 64, batch_size: 256, n_epochs: 1}
search: {algorithm: grid, max_concurrent_trials: 1}
resources: {cpus_per_trial: 1}
failure: {max_failures: 1}
evaluation: {episodes: 10, scenarios: 20, seed: 2024, baselines: [pump]}
