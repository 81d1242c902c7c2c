"""Target tracking of the paper's Section III: motion model, truth, h, EKF, PCRB (numpy)."""

from swarm_isac.tracking.ekf import (
    covariance_update,
    ekf_update,
    modelled_pcrb_step,
    pcrb_step,
    predict_covariance,
    predict_state,
)
from swarm_isac.tracking.measurement import measure, measurement_jacobian, wrap_angles
from swarm_isac.tracking.motion import ground_truth, process_noise, transition_matrix

__all__ = [
    "covariance_update",
    "ekf_update",
    "ground_truth",
    "measure",
    "measurement_jacobian",
    "modelled_pcrb_step",
    "pcrb_step",
    "predict_covariance",
    "predict_state",
    "process_noise",
    "transition_matrix",
    "wrap_angles",
]
