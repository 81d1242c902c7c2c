"""The held-out geometries that policies for any geometry are judged on, and their yardstick.

Each geometry is a scenario plus ``--set`` items. ``family`` is the any-target family itself:
its 20 held-out episodes (``heldout.HELDOUT_SEEDS``) are 20 geometries the training did not
draw. The presets and the fixed geometries beside them were never trained on by a family
policy either (a family draws them with probability zero). ``off-axis`` and ``behind`` are
the geometries of issue 14's table; ``far-side`` and ``far-lateral`` lie near the family's
250 m edge, ``overhead`` close to the BS and high.

The yardstick in a geometry is the best model-based policy there that keeps violations at
1 % or less (``YARDSTICKS``: approach-zf or mpc-zf); ``judge`` gives a policy's ratio to it in
each geometry and their geometric mean.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from swarm_isac.config import SystemConfig, load_config
from swarm_isac.experiments.heldout import HELDOUT_SEEDS, evaluate_heldout
from swarm_isac.policies.shipped import MAX_VIOLATION_RATE

GEOMETRIES: dict[str, tuple[str, tuple[str, ...]]] = {
    "family": ("any-target", ()),
    "paper": ("paper", ()),
    "far-target": ("far-target", ()),
    "off-axis": (
        "paper",
        ("target_start_position_m=[150, 80, 80]", "target_start_velocity_mps=[1, -1, 0]"),
    ),
    "behind": ("paper", ("target_start_position_m=[-150, 50, 70]",)),
    "far-side": (
        "paper",
        ("target_start_position_m=[-220, -90, 110]", "target_start_velocity_mps=[0.5, 0.5, 0]"),
    ),
    "far-lateral": (
        "paper",
        ("target_start_position_m=[0, 240, 60]", "target_start_velocity_mps=[-1, 0, 0.2]"),
    ),
    "overhead": (
        "paper",
        ("target_start_position_m=[20, 30, 115]", "target_start_velocity_mps=[0.3, 0, -0.5]"),
    ),
}
YARDSTICKS = ("approach-zf", "mpc-zf")


def geometry_config(name: str, n_uavs: int) -> SystemConfig:
    """The system of held-out geometry ``name`` flown by ``n_uavs`` UAVs."""
    scenario, sets = GEOMETRIES[name]
    return load_config(None, [*sets, f"n_uavs={n_uavs}"], scenario=scenario)


def evaluate_geometries(
    policy: str,
    n_uavs: int,
    names: Sequence[str] = tuple(GEOMETRIES),
    seeds: Sequence[int] = HELDOUT_SEEDS,
    on_done: Callable[[str, dict], None] | None = None,
) -> dict[str, dict]:
    """geometry -> ``heldout.evaluate_heldout`` summary of ``policy`` there (one episode per
    seed); ``on_done(geometry, summary)`` after each."""
    out = {}
    for name in names:
        out[name] = evaluate_heldout(policy, geometry_config(name, n_uavs), seeds)
        if on_done is not None:
            on_done(name, out[name])
    return out


def yardstick(baselines: dict[str, dict]) -> tuple[str, dict] | None:
    """The yardstick among one geometry's baseline summaries (name -> summary): the lowest
    mean trace(PCRB) of ``YARDSTICKS`` with violations <= 1 %; None if none keeps that."""
    keep = {
        k: v
        for k, v in baselines.items()
        if k in YARDSTICKS and v["violation_rate"] <= MAX_VIOLATION_RATE
    }
    if not keep:
        return None
    name = min(keep, key=lambda k: keep[k]["mean_pcrb_trace"])
    return name, keep[name]


def judge(policy: dict[str, dict], baselines: dict[str, dict[str, dict]]) -> dict:
    """A policy's standing per geometry against the yardstick: ``per_geometry`` geometry ->
    {yardstick, ratio (policy / yardstick mean trace), violation_rate}, ``geometric_mean``
    of the ratios, ``worst_ratio`` and ``max_violation_rate``.

    policy: geometry -> summary; baselines: geometry -> {baseline -> summary}."""
    rows = {}
    for name, own in policy.items():
        best = yardstick(baselines[name])
        ratio = None if best is None else own["mean_pcrb_trace"] / best[1]["mean_pcrb_trace"]
        rows[name] = {
            "yardstick": None if best is None else best[0],
            "ratio": ratio,
            "violation_rate": own["violation_rate"],
        }
    ratios = [r["ratio"] for r in rows.values() if r["ratio"] is not None]
    return {
        "per_geometry": rows,
        "geometric_mean": float(np.exp(np.mean(np.log(ratios)))) if ratios else None,
        "worst_ratio": max(ratios) if ratios else None,
        "max_violation_rate": max(r["violation_rate"] for r in rows.values()),
    }
