# Targets that come unannounced (issue 25): 1-4 intruders per episode, born at the edge of a
# 200 m circle around the BS, flying straight across it, gone when they leave it
# (swarm_isac/config/family.py IntruderFamily). Nothing is told to the tracker: the GM-PHD
# (tracker: gm-phd) finds them from detections (Swerling 1 at P_FA 1e-4) among clutter
# (5 false detections per sensor and slot). Four UAVs; everything else is the paper's.
n_uavs: 4
tracker: gm-phd
detection: swerling1
p_fa: 1.0e-4
detection_gain_db: 30.0  # the matched filter's time-bandwidth product: a 10 us pulse at 100 MHz, 1000
clutter_rate: 5.0
intruder_family:
  edge_radius_m: 200.0
  altitude_m: [40.0, 120.0]
  speed_mps: [3.0, 8.0]
  heading_spread_deg: 30.0
  births_per_episode: 2.0  # Poisson mean, then at least 1 and at most the 4 slots below
  birth_window: 0.5  # births in the first half of the episode
# the K = 4 target slots the intruders fill (their starts and appearances are drawn)
targets:
  - start_position_m: [200.0, 0.0, 80.0]
  - start_position_m: [0.0, 200.0, 80.0]
  - start_position_m: [-200.0, 0.0, 80.0]
  - start_position_m: [0.0, -200.0, 80.0]
# search-zf's raster: the fence where intruders enter (theta 57-83 deg: 40-120 m up, 200 m
# out) as 16 cells evenly round it (the array's grid holds only 8 cells there, 34-56 deg off
# the axes), swept by the beams no track holds, 2 slots a cell
search_theta_rad: [1.0, 1.45]
search_ring_cells: 16
search_dwell_slots: 2
# confirmation dwells: a beam without a track goes to the heaviest unconfirmed GM-PHD
# component of weight 0.01 or more before it takes its raster cell
search_cue_weight: 0.01
