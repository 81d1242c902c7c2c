scenario: intruders
bs_position_m:
- 0.0
- 0.0
- 0.0
bs_geodetic:
- -35.363261
- 149.16523
- 584.0
n_uavs: 4
uav_start_positions_m: null
max_speed_mps: 5.0
min_separation_m: 5.0
altitude_floor_m: 10.0
min_target_standoff_m: 0.0
target_standoff_lookahead_s: 3.0
target_standoff_sigmas: 3.0
no_fly_zones: []
no_fly_margin_m: 0.0
target_family: null
intruder_family:
  edge_radius_m: 200.0
  altitude_m:
  - 40.0
  - 120.0
  speed_mps:
  - 3.0
  - 8.0
  heading_spread_deg: 30.0
  births_per_episode: 2.0
  birth_window: 0.5
targets:
- start_position_m:
  - 200.0
  - 0.0
  - 80.0
  start_velocity_mps:
  - 0.0
  - 0.0
  - 0.0
  acceleration_mps2:
  - 0.0
  - 0.0
  - 0.0
  motion:
    model: constant_acceleration
  appear_slot: 1
  leave_slot: null
- start_position_m:
  - 0.0
  - 200.0
  - 80.0
  start_velocity_mps:
  - 0.0
  - 0.0
  - 0.0
  acceleration_mps2:
  - 0.0
  - 0.0
  - 0.0
  motion:
    model: constant_acceleration
  appear_slot: 1
  leave_slot: null
- start_position_m:
  - -200.0
  - 0.0
  - 80.0
  start_velocity_mps:
  - 0.0
  - 0.0
  - 0.0
  acceleration_mps2:
  - 0.0
  - 0.0
  - 0.0
  motion:
    model: constant_acceleration
  appear_slot: 1
  leave_slot: null
- start_position_m:
  - 0.0
  - -200.0
  - 80.0
  start_velocity_mps:
  - 0.0
  - 0.0
  - 0.0
  acceleration_mps2:
  - 0.0
  - 0.0
  - 0.0
  motion:
    model: constant_acceleration
  appear_slot: 1
  leave_slot: null
objective: gospa
process_noise_intensity: 0.1
mx: 8
my: 8
bandwidth_hz: 100000000.0
power_w: 5.0
gamma_min_db: 5.0
beta0_comm_db: -50.0
beta0_sense_db: -50.0
rician_k: 10.0
kappa_d: 1.0
kappa_theta: 1.0e-06
kappa_varphi: 1.0e-06
kappa_v: 1.0e-06
fusion_weights: null
noise_dbm: -80.0
bs_interference_dbm: -70.0
uav_interference_dbm: -70.0
rcs_target: 0.9
rcs_uav: 0.9
slots: 100
slot_duration_s: 1.0
vehicle_response: ideal
beam_position_error_m: 0.0
waypoint_command: position
lambda_s: 1.0
lambda_c: 5.0
fading: true
comm_count_target_leakage: false
crb_sinr_power: 2.0
pcrb_evaluate_at: predicted
truth_process_noise: false
m0_scale: 1.0
initial_estimate_error: false
ekf_iterations: 1
reward_comm_db: true
tracker: gm-phd
imm:
  transition_matrix:
  - - 0.95
    - 0.05
  - - 0.05
    - 0.95
  initial_probabilities:
  - 0.9
  - 0.1
  turn_rate_noise_dps: 1.0
  initial_turn_rate_sigma_dps: 5.0
gmphd:
  survival_probability: 0.99
  birth_weight: 0.05
  birth_transverse_velocity_sigma_mps: 10.0
  prune_threshold: 1.0e-05
  merge_threshold: 4.0
  max_components: 100
  confirm_threshold: 0.5
  confirm_m: 2
  confirm_n: 3
  delete_threshold: 0.05
  delete_slots: 2
  gospa_cutoff_m: 20.0
  gospa_p: 2.0
pole_guard_sigmas: 3.0
track_reinit: false
detection: swerling1
p_fa: 0.0001
detection_gain_db: 30.0
clutter_rate: 5.0
surveillance_range_m:
- 0.0
- 300.0
surveillance_theta_rad:
- 0.0
- 1.5707963267948966
surveillance_varphi_rad:
- -3.141592653589793
- 3.141592653589793
search_theta_rad:
- 1.0
- 1.45
search_dwell_slots: 2
search_ring_cells: 16
search_cue_weight: 0.01
surveillance_radial_velocity_mps:
- -20.0
- 20.0
