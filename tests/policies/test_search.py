"""search-zf: approach-zf whose beams without a confirmed track sweep a raster."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from swarm_isac.config import ConfigError, build_config
from swarm_isac.env import IsacCore
from swarm_isac.env.core import Observation
from swarm_isac.env.rfs import Cues
from swarm_isac.isac.array import direction_cosines
from swarm_isac.policies import make_policy
from swarm_isac.policies.search import search_cells


def test_the_raster_covers_the_hemisphere_at_the_arrays_resolution():
    cfg = build_config({})
    cells = search_cells(cfg, 150.0)
    assert cells.shape == (49, 3)  # the 0.25-spaced grid inside the unit disc
    np.testing.assert_allclose(np.linalg.norm(cells, axis=-1), 150.0)
    psi, phi = direction_cosines(cells, np.zeros(3))
    np.testing.assert_allclose(np.unique(np.round(psi, 9)), np.arange(-4, 5) * 2 / cfg.mx)
    assert (cells[:, 2] >= 0).all() and np.hypot(psi, phi).max() <= 1.0
    grid = {"scenario": "intruders", "search_ring_cells": None}
    fence = search_cells(build_config(grid), 150.0)
    theta = np.arccos(fence[:, 2] / 150.0)
    assert len(fence) == 8 and (theta >= 1.0).all() and (theta <= 1.45).all()


def observation(cfg, slot, tracked):
    b, k = tracked.shape
    estimate = np.zeros((b, k, 6))
    estimate[..., :3] = [30.0, 40.0, 50.0]
    return Observation(np.zeros((b, cfg.n_uavs)), np.broadcast_to(cfg.uav_positions0,
                       (b, cfg.n_uavs, 3)).copy(), np.zeros(b), estimate, slot, np.zeros((b, k)),
                       target_tracked=tracked)  # fmt: skip


def test_tracked_slots_keep_their_track_and_empty_ones_sweep_every_cell_for_a_dwell():
    cfg = build_config({"scenario": "intruders"})
    policy = make_policy("search-zf", cfg, 0)
    cells = policy.cells
    tracked = np.array([[True, False, False, False], [False] * 4])
    lit = {}
    rounds = -(-len(cells) // cfg.n_targets)
    for slot in range(1, rounds * cfg.search_dwell_slots + 1):
        looks = policy.looks(observation(cfg, slot, tracked))
        assert looks[0, 0].tolist() == [30.0, 40.0, 50.0]  # the track keeps its beam
        for point in looks[1]:
            gap = np.linalg.norm(cells - point, axis=-1)
            assert gap.min() < 1e-9  # on a cell
            lit.setdefault(int(np.argmin(gap)), []).append(slot)
    assert sorted(lit) == list(range(len(cells)))  # every cell, within ceil(C / K) rounds
    for slots in lit.values():  # each lit for a dwell of consecutive slots
        assert len(slots) % cfg.search_dwell_slots == 0
        assert slots[1] - slots[0] == 1


def test_told_every_target_search_zf_is_approach_zf_bit_for_bit():
    cfg = build_config({"slots": 3})
    core = IsacCore(cfg, batch=2, seed=1)
    obs = core.observation()
    assert obs.target_tracked is None
    search = make_policy("search-zf", cfg, 0).act(obs)
    approach = make_policy("approach-zf", cfg, 0).act(obs)
    assert search.beams.tobytes() == approach.beams.tobytes()
    assert search.waypoints.tobytes() == approach.waypoints.tobytes()


def test_a_raster_outside_every_direction_is_refused():
    cfg = build_config({"search_theta_rad": [1.5, 1.55], "surveillance_varphi_rad": [0.0, 0.1]})
    with pytest.raises(ValueError, match="search_theta_rad: no raster cell of search-zf"):
        make_policy("search-zf", cfg, 0)
    with pytest.raises(ConfigError, match="search_dwell_slots"):
        build_config({"search_dwell_slots": 0})


def test_mpc_search_zf_flies_mpc_zf_s_waypoints_with_the_raster_s_beams():
    """On an intruders observation (slots empty and tracked), its waypoints are mpc-zf's and
    its beams search-zf's design at them; told every target, it is mpc-zf bit for bit."""
    cfg = build_config({"scenario": "intruders"})
    tracked = np.array([[True, False, False, False], [False] * 4])
    obs = observation(cfg, 3, tracked)
    both = make_policy("mpc-search-zf", cfg, 0).act(obs)
    plan = make_policy("mpc-zf", cfg, 0).act(obs)
    assert both.waypoints.tobytes() == plan.waypoints.tobytes()
    raster = make_policy("search-zf", cfg, 0)
    assert both.beams.tobytes() == raster.beams(obs, both.waypoints).tobytes()
    assert both.beams.tobytes() != plan.beams.tobytes()  # the empty slots' beams search
    told = build_config({"slots": 3})
    obs = IsacCore(told, batch=2, seed=1).observation()
    both, plan = (make_policy(p, told, 0).act(obs) for p in ("mpc-search-zf", "mpc-zf"))
    assert both.beams.tobytes() == plan.beams.tobytes()
    assert both.waypoints.tobytes() == plan.waypoints.tobytes()


def test_cues_heavy_enough_take_the_empty_slots_before_the_raster():
    """search_cue_weight: the empty slots, in slot order, take the cues of at least that
    weight, heaviest first; tracked slots keep their track, the other empty ones their cell;
    with the key null the raster alone."""
    cfg = build_config({"scenario": "intruders"})
    assert cfg.search_cue_weight == 0.01
    tracked = np.array([[False, True, False, False], [True] * 4, [False] * 4])
    states = np.zeros((3, 4, 6))
    states[..., :3] = np.arange(36.0).reshape(3, 4, 3) + 100.0
    weights = np.array([[0.4, 0.02, 0.009, 0.0], [0.9, 0.5, 0.2, 0.1], [0.0] * 4])
    obs = observation(cfg, 3, tracked)
    raster = make_policy("search-zf", cfg, 0).looks(obs)
    cued = replace(obs, cues=Cues(states, weights))
    looks = make_policy("search-zf", cfg, 0).looks(cued)
    np.testing.assert_array_equal(looks[0, 0], states[0, 0, :3])  # the heaviest cue
    np.testing.assert_array_equal(looks[0, 1], [30.0, 40.0, 50.0])  # the track
    np.testing.assert_array_equal(looks[0, 2], states[0, 1, :3])  # the next one, 0.02
    np.testing.assert_array_equal(looks[0, 3], raster[0, 3])  # 0.009 is too light: its cell
    np.testing.assert_array_equal(looks[1:], raster[1:])  # all tracked; no cue
    off = build_config({"scenario": "intruders", "search_cue_weight": None})
    np.testing.assert_array_equal(make_policy("search-zf", off, 0).looks(cued), raster)
    with pytest.raises(ConfigError, match="search_cue_weight"):
        build_config({"search_cue_weight": 1.5})


def test_a_ring_raster_lays_its_cells_evenly_round_the_fence():
    """search_ring_cells C (16 on intruders): C cells at the fence's middle polar angle,
    evenly in azimuth and in order; null keeps the grid (8 cells on the fence, none near the
    axes, where the ring has them)."""
    assert build_config({"scenario": "intruders"}).search_ring_cells == 16
    cfg = build_config({"scenario": "intruders", "search_ring_cells": 12})
    cells = search_cells(cfg, 150.0)
    assert cells.shape == (12, 3)
    np.testing.assert_allclose(np.linalg.norm(cells, axis=-1), 150.0)
    np.testing.assert_allclose(np.arccos(cells[:, 2] / 150.0), 1.225)  # [1.0, 1.45]'s middle
    azimuth = np.unwrap(np.arctan2(cells[:, 1], cells[:, 0]))
    np.testing.assert_allclose(np.diff(azimuth), 2 * np.pi / 12)
    assert np.abs(azimuth[0] + np.pi - np.pi / 12) < 1e-12  # the first share's middle
    grid = search_cells(build_config({"scenario": "intruders", "search_ring_cells": None}), 150.0)
    on_axes = np.abs(np.sin(2 * np.arctan2(grid[:, 1], grid[:, 0])))  # 0 on an axis
    assert on_axes.min() > 0.9  # the grid's cells lie 34-56 degrees off the axes
    assert make_policy("search-zf", cfg, 0).cells.tobytes() == cells.tobytes()
    with pytest.raises(ConfigError, match="search_ring_cells"):
        build_config({"search_ring_cells": 0})
