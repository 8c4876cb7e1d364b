!!python/object/apply:collections.OrderedDict
- - - algo
    - sac
  - - env
    - RoverSoilDrop-v0
  - - env_kwargs
    - null
  - - gym_packages
    - - rover_soil_env
