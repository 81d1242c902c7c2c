"""Physics of the paper's Section II, numpy only, batched over a leading axis B."""

from swarm_isac.isac.array import array_gains, normalise_power, steering_vector
from swarm_isac.isac.crb import fused_crb, sensing_crb
from swarm_isac.isac.detection import (
    Clutter,
    Detections,
    SurveillanceRegion,
    clutter_intensity,
    detection_probability,
    draw_clutter,
    draw_detections,
    sensor_sinrs,
)
from swarm_isac.isac.links import (
    Fading,
    LinkGains,
    LinkReport,
    UavLinks,
    evaluate_links,
    link_gains,
    uav_links,
)
from swarm_isac.isac.sinr import bs_sensing_sinr, comm_sinr, uav_sensing_sinr

__all__ = [
    "Clutter",
    "Detections",
    "Fading",
    "LinkGains",
    "LinkReport",
    "SurveillanceRegion",
    "UavLinks",
    "array_gains",
    "bs_sensing_sinr",
    "clutter_intensity",
    "comm_sinr",
    "detection_probability",
    "draw_clutter",
    "draw_detections",
    "evaluate_links",
    "fused_crb",
    "link_gains",
    "normalise_power",
    "sensing_crb",
    "sensor_sinrs",
    "steering_vector",
    "uav_links",
    "uav_sensing_sinr",
]
