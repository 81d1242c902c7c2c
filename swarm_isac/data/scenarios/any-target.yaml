# A family of geometries: every episode draws the target's start from its seed
# (swarm_isac/env/family.py). Everything else is the paper's (paper.yaml).
target_family:
  horizontal_distance_m: [30.0, 250.0]  # from the BS, at a uniform azimuth
  altitude_m: [40.0, 120.0]
  speed_mps: [0.0, 2.0]  # in a uniform direction; vertical part clipped to keep the bounds
  altitude_bounds_m: [20.0, 150.0]  # over the whole episode
  acceleration_probability: 0.5  # target_acceleration_mps2 in this share of episodes, else 0
