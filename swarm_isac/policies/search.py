"""``search-zf``: approach-zf whose spare target beams search the surveillance region.

With ``tracker: gm-phd`` a target slot holds a confirmed track or nothing
(``Observation.target_tracked``). approach-zf steers every target beam at its slot's
estimate, which for an empty slot is a prior (the intruders' edge ring) or a deleted track's
coasted state: those beams look where nothing is known to be. ``search-zf`` keeps
approach-zf's UAVs (each flies toward its slot's estimate, a track or the slot's prior on the
edge, so the UAVs also search where targets enter), its zero-forcing UAV beams and its power
control, and steers the beam of each empty slot at a raster cell instead; the beams of
confirmed tracks stay maximum-ratio on them.

The raster (``search_cells``): the BS's 8 x 8 array resolves directions in direction
cosines (psi, phi) = (x, y) / d, its beams about 2 / M_x by 2 / M_y wide (first nulls); the
cells are the points of that square grid inside the polar interval ``search_theta_rad``
(default the region's, ``surveillance_theta_rad``: the upper hemisphere, 49 cells) and the
azimuths ``surveillance_varphi_rad``, in rows of phi. A thin band such as ``intruders``'
fence holds few grid points (8, at azimuths 34-56 degrees off the axes, none on them), so
``search_ring_cells`` C lays the raster instead as C cells evenly round the ring at the
band's middle polar angle (``ring_directions``). Slot k's beam takes cell
(r K + k) mod C in dwell round r = (t - 1) // ``search_dwell_slots``: the K beams sweep
interleaved, each cell is lit for ``search_dwell_slots`` slots in a row (2, the default:
what the GM-PHD's 2-of-3 confirmation needs), and the
whole region once every ceil(C / K) dwell rounds (with no track). A cell's beam is designed
as for a target at ``search_range_m`` along its direction (the range enters only the UAVs'
modelled echo interference).

Confirmation dwells (``search_cue_weight``, on in ``intruders``): a detection far out often
leaves only a light component behind, which the raster leaves before a second detection
can confirm it. With the key set, the empty slots, in slot order, take the GM-PHD's
heaviest unconfirmed components (``Observation.cues``, predicted to the slot) that weigh at
least ``search_cue_weight``, heaviest first, and only the rest take their raster cells: a
radar's confirmation dwell after a search detection. null (the default): the raster alone.

Power (stated rule, hover-zf's): each UAV gets the least power that meets gamma_min plus the
margin on line of sight, and the K target beams, tracks and search alike, share the rest
equally. With every slot tracked, or with ekf and imm (told every target), search-zf is
approach-zf bit for bit.

``mpc-search-zf`` flies mpc-zf's planned waypoints with the same raster beams
(``SearchPlannerPolicy``).
"""

from __future__ import annotations

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.env.core import Observation
from swarm_isac.policies.model_based import ApproachPolicy, model_beams
from swarm_isac.policies.planner import PlannerPolicy


def search_cells(cfg: SystemConfig, range_m: float) -> np.ndarray:
    """The raster's cells as points ``range_m`` from the BS, (C, 3) m (module doc), in the
    polar band ``search_theta_rad`` (default ``surveillance_theta_rad``) and the azimuths
    ``surveillance_varphi_rad``: with ``search_ring_cells`` the ring (``ring_directions``),
    else the grid (``grid_directions``)."""
    band, azimuths = cfg.search_theta_rad or cfg.surveillance_theta_rad, cfg.surveillance_varphi_rad
    if cfg.search_ring_cells is not None:
        unit = ring_directions(cfg.search_ring_cells, band, azimuths)
    else:
        unit = grid_directions(cfg.mx, cfg.my, band, azimuths)
    return np.asarray(cfg.bs_position_m, dtype=float) + range_m * unit


def grid_directions(
    mx: int, my: int, band: tuple[float, float], azimuths: tuple[float, float]
) -> np.ndarray:
    """Unit vectors (C, 3) of the grid at spacing 2 / mx in psi and 2 / my in phi, centred on
    the zenith, inside the polar ``band`` and the ``azimuths`` (rad, each (low, high)), in
    rows of phi."""
    psi = np.arange(-1.0, 1.0 + 1e-9, 2.0 / mx)
    phi = np.arange(-1.0, 1.0 + 1e-9, 2.0 / my)
    grid_phi, grid_psi = np.meshgrid(phi, psi, indexing="ij")
    psi, phi = grid_psi.ravel(), grid_phi.ravel()
    sin_theta = np.hypot(psi, phi)
    inside = sin_theta <= 1.0
    theta = np.arcsin(np.minimum(sin_theta, 1.0))
    azimuth = np.arctan2(phi, psi)
    (t_lo, t_hi), (a_lo, a_hi) = band, azimuths
    inside &= (theta >= t_lo) & (theta <= t_hi) & (azimuth >= a_lo) & (azimuth <= a_hi)
    up = np.sqrt(np.maximum(1.0 - sin_theta**2, 0.0))
    unit = np.stack([psi, phi, up], axis=-1)[inside]
    if unit.shape[0] == 0:
        raise ValueError(
            "search_theta_rad: no raster cell of search-zf lies in it and "
            "surveillance_varphi_rad; widen them"
        )
    return unit


def ring_directions(
    count: int, band: tuple[float, float], azimuths: tuple[float, float]
) -> np.ndarray:
    """Unit vectors (count, 3) at the polar angle midway through ``band``, at azimuths evenly
    spaced over ``azimuths`` (rad, each (low, high)), each at the middle of its share, in
    order of azimuth (so the K beams lit together are neighbours)."""
    theta = 0.5 * (band[0] + band[1])
    azimuth = azimuths[0] + (azimuths[1] - azimuths[0]) * (np.arange(count) + 0.5) / count
    return np.stack([np.sin(theta) * np.cos(azimuth), np.sin(theta) * np.sin(azimuth),
                     np.full(count, np.cos(theta))], axis=-1)  # fmt: skip


class RasterSearch:
    """The raster's beams (module doc) for a model-based policy with ``cfg``, ``kind`` and
    ``sinr_target`` (``model_based.ModelBasedPolicy``): its waypoints stay its own."""

    cfg: SystemConfig
    kind: str
    sinr_target: float

    def start_search(self, search_range_m: float = 150.0) -> None:
        """The raster of ``self.cfg``, each cell's beam designed for ``search_range_m`` (m)."""
        self.dwell_slots = self.cfg.search_dwell_slots
        self.cells = search_cells(self.cfg, search_range_m)

    def looks(self, obs: Observation) -> np.ndarray:
        """Where each target beam points, (B, K, 3) m: the slot's estimate where it holds a
        confirmed track, else a cue heavy enough (module doc), else its raster cell for this
        slot."""
        estimate = obs.target_estimate[..., :3]
        if obs.target_tracked is None:
            return estimate
        k = estimate.shape[1]
        rounds = (obs.slot - 1) // self.dwell_slots
        cell = self.cells[(rounds * k + np.arange(k)) % self.cells.shape[0]]  # (K, 3)
        looks = np.where(obs.target_tracked[..., None], estimate, cell[None])
        least = self.cfg.search_cue_weight
        if least is None or obs.cues is None:
            return looks
        empty = ~obs.target_tracked  # (B, K)
        rank = np.cumsum(empty, axis=1) - 1  # each empty slot's place among them
        heavy = (obs.cues.weights >= least).sum(axis=1)  # (B,): cues come heaviest first
        dwell = empty & (rank < heavy[:, None])
        cue = np.take_along_axis(obs.cues.states[..., :3],
                                 np.clip(rank, 0, obs.cues.weights.shape[1] - 1)[..., None],
                                 axis=1)  # fmt: skip
        return np.where(dwell[..., None], cue, looks)

    def beams(self, obs: Observation, waypoints: np.ndarray) -> np.ndarray:
        beams, _ = model_beams(self.cfg, waypoints, self.looks(obs), self.kind, self.sinr_target)
        return beams


class SearchPolicy(RasterSearch, ApproachPolicy):
    """``search-zf`` (module doc): approach-zf with the empty slots' beams on the raster."""

    def __init__(self, cfg: SystemConfig) -> None:
        ApproachPolicy.__init__(self, cfg)
        self.name = "search-zf"
        self.start_search()


class SearchPlannerPolicy(RasterSearch, PlannerPolicy):
    """``mpc-search-zf``: mpc-zf's waypoints and the raster's beams (module doc). Its plans
    count every target slot's modelled trace(PCRB), an empty slot's at its prior on the
    region's edge, where targets enter: that term sends the UAVs to search there."""

    def __init__(self, cfg: SystemConfig) -> None:
        PlannerPolicy.__init__(self, cfg)
        self.name = "mpc-search-zf"
        self.start_search()
