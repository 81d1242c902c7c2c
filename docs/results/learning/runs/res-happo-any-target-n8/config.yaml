scenario: any-target
bs_position_m:
- 0.0
- 0.0
- 0.0
bs_geodetic:
- -35.363261
- 149.16523
- 584.0
n_uavs: 8
uav_start_positions_m: null
max_speed_mps: 5.0
min_separation_m: 5.0
altitude_floor_m: 10.0
target_family:
  horizontal_distance_m:
  - 30.0
  - 250.0
  altitude_m:
  - 40.0
  - 120.0
  speed_mps:
  - 0.0
  - 2.0
  altitude_bounds_m:
  - 20.0
  - 150.0
  acceleration_probability: 0.5
target_acceleration_mps2:
- 0.02
- -0.02
- 0.02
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
