# The paper's scenario with the target starting far out: 200 m down-range at 80 m instead of
# [60, 0, 60] m (about 3.4x the distance from the BS). Everything else is the paper's
# (paper.yaml, i.e. the SystemConfig defaults).
target_start_position_m: [200.0, 0.0, 80.0]
