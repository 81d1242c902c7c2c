# A target that turns: it flies north at 4 m/s for 10 slots, turns left at 3 deg/s for 30
# slots (a quarter circle of radius 76.4 m about the BS at 50 m up), then flies west for 10.
# The trackers model it as flying straight and steady: process_noise_intensity is 0.001
# m^2/s^3 instead of the paper's 0.1 (the turn's 0.21 m/s^2 is then a manoeuvre, not noise).
# Everything else is the paper's (paper.yaml). Compare tracker: ekf with tracker: imm.
slots: 50
target_start_position_m: [76.394, -40.0, 50.0]
target_start_velocity_mps: [0.0, 4.0, 0.0]
target_motion:
  model: coordinated_turn
  turns:
    - {start_slot: 10, stop_slot: 40, rate_dps: 3.0}
process_noise_intensity: 0.001
