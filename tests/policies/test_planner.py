"""mpc-zf: the receding-horizon planner keeps the communication constraint in every geometry,
flies safely, and tracks where approach-zf collapses."""

import numpy as np
import pytest

from swarm_isac.config import load_config
from swarm_isac.env import IsacCore
from swarm_isac.experiments.heldout import evaluate_heldout
from swarm_isac.policies import load
from swarm_isac.policies.planner import PlannerPolicy

SEEDS = list(range(10_000, 10_006))
GEOMETRIES = {
    "paper": ("paper", []),
    "far-target": ("far-target", []),
    "off-axis": (
        "paper",
        ["target_start_position_m=[150, 80, 80]", "target_start_velocity_mps=[1, -1, 0]"],
    ),
    "behind": ("paper", ["target_start_position_m=[-150, 50, 70]"]),
    "family": ("any-target", []),
}


def system(name: str, *sets: str):
    scenario, own = GEOMETRIES[name]
    return load_config(None, [*own, "slots=60", *sets], scenario=scenario)


@pytest.mark.parametrize("name", sorted(GEOMETRIES))
def test_violations_stay_at_or_below_one_percent_in_every_geometry(name):
    """Measured 0.06-0.1 % on the full 100-slot episodes: the 10 dB margin over the fades."""
    summary = evaluate_heldout("mpc-zf", system(name), SEEDS)
    assert summary["violation_rate"] <= 0.01, summary["violation_rate"]
    assert summary["safety_interventions"] == 0


def test_on_line_of_sight_every_planned_slot_meets_gamma_min():
    """Without fading the model is the channel: each flown slot keeps SINR >= gamma_min."""
    for name in ("off-axis", "family"):
        cfg = system(name, "fading=false")
        summary = evaluate_heldout("mpc-zf", cfg, SEEDS)
        assert summary["violation_rate"] == 0.0, name


def test_it_tracks_where_approach_zf_collapses():
    cfg = system("off-axis")
    planner = evaluate_heldout("mpc-zf", cfg, SEEDS)["mean_pcrb_trace"]
    approach = evaluate_heldout("approach-zf", cfg, SEEDS)["mean_pcrb_trace"]
    assert planner < 0.5 * approach, (planner, approach)


def fly(cfg, seeds: list[int], policy_seed: int) -> np.ndarray:
    """The waypoints mpc-zf flies in one episode per seed, (B, T+1, N, 3) m."""
    core, policy = IsacCore(cfg, batch=len(seeds), seed=seeds), load("mpc-zf", cfg, policy_seed)
    obs, flown = core.observation(), [core.uav_positions.copy()]
    for _ in range(cfg.slots):
        action = policy.act(obs)
        core.step(action.waypoints, action.beams)
        flown.append(action.waypoints)
        obs = core.observation()
    return np.stack(flown, axis=1)


def test_waypoints_keep_the_flight_limits_and_plans_do_not_depend_on_the_batch():
    cfg = load_config(None, ["n_uavs=4", "slots=15"], scenario="any-target")
    path = fly(cfg, [1, 2, 3], 7)
    # deterministic, and an environment's plan is its own: alone or in another batch
    assert np.array_equal(fly(cfg, [1, 2, 3], 8), path)
    assert np.allclose(fly(cfg, [2], 7)[0], path[1], rtol=0, atol=1e-9)
    steps = np.linalg.norm(np.diff(path, axis=1), axis=-1)
    assert steps.max() <= cfg.max_step_m + 1e-9
    assert path[..., 2].min() >= cfg.altitude_floor_m
    gaps = np.linalg.norm(path[:, :, :, None] - path[:, :, None], axis=-1)
    gaps[..., np.arange(4), np.arange(4)] = np.inf
    assert gaps.min() >= cfg.min_separation_m - 1e-9
    assert steps.mean() > 1.0  # it flies, it does not hover in place


def test_bad_settings_name_what_is_allowed():
    with pytest.raises(ValueError, match="mpc-zf: needs horizon >= 1"):
        PlannerPolicy(load_config(), horizon=0)
