# The paper's scenario: Table SystemParameters (and SPEC.md's readings of the paper), i.e.
# exactly the SystemConfig defaults (tests/test_config.py keeps the two equal). Every other
# scenario is this one plus the keys its own file sets. Units: SI, dB/dBm where named.

# geometry and motion
bs_position_m: [0.0, 0.0, 0.0]
bs_geodetic: [-35.363261, 149.16523, 584.0]  # lat deg, lon deg, alt m (ArduPilot SITL's CMAC)
n_uavs: 2
uav_start_positions_m: null  # default_uav_positions(N): [30, +-10, 70] for N = 2
max_speed_mps: 5.0
min_separation_m: 5.0
altitude_floor_m: 10.0
min_target_standoff_m: 0.0  # none offline (the paper); missions default to 20 m
target_standoff_sigmas: 3.0  # k: the standoff grows by k sigma of the predicted target position
target_standoff_lookahead_s: 3.0  # and about where the target will be within 3 s
no_fly_zones: []  # none; cylinders {centre_m, radius_m} or polygons {vertices_m}, floor_m..ceiling_m
no_fly_margin_m: 0.0  # kept from every zone, on top of half a slot's largest step
target_start_position_m: [60.0, 0.0, 60.0]
target_start_velocity_mps: [-1.0, 1.0, -1.0]
target_family: null  # one fixed start (any-target.yaml: a family of them)
intruder_family: null  # the targets as listed (intruders.yaml: 1-4 unannounced intruders)
target_acceleration_mps2: [0.02, -0.02, 0.02]
target_motion: {model: constant_acceleration}  # the paper's; or coordinated_turn, singer, waypoints
targets: null  # one target, the keys above; or a list of K (two-targets.yaml)
objective: sum  # rho over the targets: sum of their trace(PCRB), or max
process_noise_intensity: 0.1

# array and radio
mx: 8
my: 8
bandwidth_hz: 100.0e+6
power_w: 5.0
gamma_min_db: 5.0
beta0_comm_db: -50.0
beta0_sense_db: -50.0
rician_k: 10.0
kappa_d: 1.0
kappa_theta: 1.0e-6
kappa_varphi: 1.0e-6
kappa_v: 1.0e-6
fusion_weights: null  # 1/(N+1) each
noise_dbm: -80.0
bs_interference_dbm: -70.0
uav_interference_dbm: -70.0
rcs_target: 0.9
rcs_uav: 0.9

# time
slots: 100
slot_duration_s: 1.0
vehicle_response: ideal  # at each waypoint at once (the paper); arducopter, px4: fitted vehicles
waypoint_command: position  # the waypoints; lead: placed so that the modelled vehicle ends on them
beam_position_error_m: 0.0  # plain zero forcing; metres RMS or fit: nulls widened over that error

# reward (eq. Reward)
lambda_s: 1.0
lambda_c: 5.0

# SPEC.md options
fading: true
comm_count_target_leakage: false
crb_sinr_power: 2.0
pcrb_evaluate_at: predicted
truth_process_noise: false
m0_scale: 1.0
initial_estimate_error: false
ekf_iterations: 1
reward_comm_db: true
tracker: ekf  # the paper's; imm: constant velocity + coordinated turn (config/motion.py)
imm:
  transition_matrix: [[0.95, 0.05], [0.05, 0.95]]  # [CV, CT] Markov matrix
  initial_probabilities: [0.9, 0.1]
  turn_rate_noise_dps: 1.0  # turn-rate random walk, deg/s per sqrt(s)
  initial_turn_rate_sigma_dps: 5.0
pole_guard_sigmas: 3.0  # direction cosines where the zenith is within 3 sigma of the prediction (0 = never)
track_reinit: false  # the paper's tracker is never restarted; true: a lost track restarts from the measurement

# detection and clutter (swarm_isac/isac/detection.py)
detection: perfect  # every echo detected (the paper's); swerling1: P_D = p_fa^(1 / (1 + SINR)) per sensor
p_fa: 1.0e-4  # false-alarm probability
detection_gain_db: 0.0  # the detector's integration gain on the sensing SINR (the CRBs keep the SINR)
clutter_rate: 0.0  # false detections per sensor per slot (Poisson mean), uniform over the region
surveillance_range_m: [0.0, 300.0]  # m: every shipped scenario's targets (any-target: up to 291.5 m)
surveillance_theta_rad: [0.0, 1.5707963267948966]  # polar angle from the zenith: the upper hemisphere
surveillance_varphi_rad: [-3.141592653589793, 3.141592653589793]  # azimuth: all round
surveillance_radial_velocity_mps: [-20.0, 20.0]  # a small UAS's top speed either way
search_theta_rad: null  # search-zf's raster: the region's polar angles
search_dwell_slots: 2  # slots search-zf lights each raster cell
search_ring_cells: null  # search-zf's raster: the grid (an int: that many cells round the ring)
search_cue_weight: null  # search-zf's confirmation dwells: none (the raster only)

# the GM-PHD tracker (tracker: gm-phd; swarm_isac/env/rfs.py) and GOSPA (every tracker)
gmphd:
  survival_probability: 0.99  # p_S per slot
  birth_weight: 0.05  # a measurement-driven birth's weight (times the unexplained share)
  birth_transverse_velocity_sigma_mps: 10.0  # a birth's sigma of the unmeasured velocity
  prune_threshold: 1.0e-5  # components lighter are dropped
  merge_threshold: 4.0  # squared Mahalanobis distance under which components merge
  max_components: 100  # per environment
  confirm_threshold: 0.5  # confirmed: weight >= 0.5 ...
  confirm_m: 2  # ... in 2 ...
  confirm_n: 3  # ... of the last 3 slots
  delete_threshold: 0.05  # deleted: weight under 0.05 ...
  delete_slots: 2  # ... 2 slots in a row
  gospa_cutoff_m: 20.0  # GOSPA's cut-off c, m (alpha = 2)
  gospa_p: 2.0  # GOSPA's exponent
