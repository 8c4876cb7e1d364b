# Project settings that are not hyperparameters (RL Zoo would reject them in ppo.yml/sac.yml).
evaluation:
  scenarios: 200        # default of `rover-soil evaluate --scenarios`
  seed: 2024            # evaluation stream default_rng([seed, 0x5EED]); training never uses it
  env_kwargs: {}        # RoverSoilDrop-v0 arguments for every controller (default: damping 0.3)
tuning:
  # grid searched by `rover-soil tune` on training env seeds 1000..1199
  grid:
    pump: {push: [0.6, 1.0], pull: [0.3, 0.6, 1.0], margin: [0.0, 0.01, 0.02, 0.04]}
    capacity-pump: {pull: [0.6, 1.0], margin: [0.0, 0.01, 0.02], safety: [0.8, 0.9, 0.97], hold: [0.5, 1.0]}
# controllers: {pump: {push: 1.0}}   # optional overrides of the tuned parameters (agents/data/controllers.yml)
