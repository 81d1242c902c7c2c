# Two targets at once (K = 2): the paper's target, and a second one farther out (136 m from
# the BS, 80 m up) crossing slowly toward the south-east. The BS has one beam per target
# after the UAV beams; every UAV senses both; rho is the sum of their trace(PCRB)
# (objective: max for the worse one). Everything else is the paper's (paper.yaml).
# The shipped K = 2 policy flies it with four UAVs: --set n_uavs=4.
targets:
  - start_position_m: [60.0, 0.0, 60.0]
    start_velocity_mps: [-1.0, 1.0, -1.0]
    acceleration_mps2: [0.02, -0.02, 0.02]
  - start_position_m: [-40.0, 110.0, 80.0]
    start_velocity_mps: [1.0, -0.5, 0.0]
