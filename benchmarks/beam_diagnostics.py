"""Per-slot beam diagnostics of learned and model-based policies on the same episodes.

Run: ``.venv/bin/python benchmarks/beam_diagnostics.py [--episodes 8] [--policies ...]
[--slots 100] [--scenario paper] [--json OUT]``.
Each policy plays K episodes of the named scenario (``--scenario``, paper) in one batched
``IsacCore`` with one seed per episode (10000 + k, so every policy sees the same truth and
fading), its waypoints through the safety filter as in ``experiments.rollout``. Per slot
(``experiments.beams.slot_measures``) it measures the target beam w_0 -- pointing error of
its pattern's peak from the predicted target, its normalised gain there, its power share --
the power shares of the UAV beams, the SINRs and each UAV beam's leakage toward the target.
It is a single-target diagnostic: with K targets it measures target 0 and its beam
(column N of W, after the N UAV beams).
It prints a markdown table, one column per policy: the median over all K x T slots of each
measure (per UAV where there is one per UAV), its 10-90 % range in brackets, and mean
trace(PCRB) over episodes and slots. ``--json OUT`` writes the same numbers.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import NamedTuple

import numpy as np

from swarm_isac.config import SystemConfig, load_config
from swarm_isac.env import IsacCore, safe_waypoints, safety_limits
from swarm_isac.experiments.beams import slot_measures
from swarm_isac.policies import load

DEFAULT_POLICIES = ["c-happo-n2", "nqr-n2", "hover-zf", "approach-zf"]
FIRST_SEED = 10000


def play(name: str, cfg: SystemConfig, episodes: int) -> dict[str, np.ndarray]:
    """One batch of ``episodes`` episodes; every measure stacked over slots: (K, T, ...)."""
    seeds = list(range(FIRST_SEED, FIRST_SEED + episodes))
    policy = load(name, cfg)
    core = IsacCore(cfg, batch=episodes, seed=seeds)
    obs = core.observation()
    policy.reset(FIRST_SEED)
    limits = safety_limits(cfg)
    slots: list[dict[str, np.ndarray]] = []
    done = False
    while not done:
        action = policy.act(obs)
        result = core.step(
            safe_waypoints(obs.uav_positions, action.waypoints, limits), action.beams
        )
        slots.append(slot_measures(result, obs.target_estimate[:, 0, :3], cfg))
        obs = core.observation()
        done = result.done
    return {k: np.stack([s[k] for s in slots], axis=1) for k in slots[0]}


class Row(NamedTuple):
    """One table row: the measure ``key`` of ``slot_measures`` (its entry ``column`` of
    the last axis, or all of them pooled), formatted with ``fmt``, absolute if asked."""

    label: str
    key: str
    fmt: str
    column: int | None = None
    absolute: bool = False


def rows(n_uavs: int) -> list[Row]:
    """The table's rows, target beam first, then the UAV beams, SINRs and geometry."""
    w0, uavs = "target beam w_0", range(n_uavs)
    return [
        Row(f"{w0}: pointing error (direction cosines)", "pointing_error_dc", ".4f"),
        Row(f"{w0}: abs. error along psi (x)", "pointing_error_psi_dc", ".4f", absolute=True),
        Row(f"{w0}: abs. error along phi (y)", "pointing_error_phi_dc", ".4f", absolute=True),
        Row(f"{w0}: pointing error (deg between directions)", "pointing_error_deg", ".2f"),
        Row(f"{w0}: pointing error (deg, boresight-equiv.)", "pointing_error_boresight_deg", ".2f"),
        Row(f"{w0}: normalised gain at predicted target (dB)", "target_gain_db", ".2f"),
        Row(f"{w0}: power wasted, 1 - gain", "target_power_wasted", ".3f"),
        Row(f"{w0}: power share (of P)", "power_share", ".3f", n_uavs),
        *(Row(f"UAV beam w_{n + 1}: power share (of P)", "power_share", ".4f", n) for n in uavs),
        Row(f"{w0}: matched power, share x gain (dB of P)", "matched_target_power_db", ".2f"),
        *(
            Row(f"UAV beam w_{n + 1}: leakage at target re w_0 (dB)", "leakage_db", ".1f", n)
            for n in uavs
        ),
        Row("BS sensing SINR (dB)", "sinr_bs_sensing_db", ".2f"),
        *(Row(f"UAV {n + 1} sensing SINR (dB)", "sinr_uav_sensing_db", ".2f", n) for n in uavs),
        *(Row(f"UAV {n + 1} communication SINR (dB)", "sinr_comm_db", ".2f", n) for n in uavs),
        Row("fused range CRB sigma_d^2 (m^2)", "crb_range_m2", ".3g"),
        *(Row(f"UAV {n + 1}-target distance (m)", "uav_target_distance_m", ".1f", n) for n in uavs),
    ]


def summarise(data: dict[str, np.ndarray], n_uavs: int) -> dict[str, dict[str, float]]:
    """Median and 10 / 90 % quantiles of each row's values, plus mean trace(PCRB)."""
    out: dict[str, dict[str, float]] = {}
    for row in rows(n_uavs):
        values = data[row.key] if row.column is None else data[row.key][..., row.column]
        values = np.abs(values) if row.absolute else values
        p10, median, p90 = np.quantile(values.ravel(), [0.1, 0.5, 0.9])
        out[row.label] = {"median": float(median), "p10": float(p10), "p90": float(p90)}
    out["mean trace(PCRB)"] = {"mean": float(data["pcrb_trace"].mean())}
    return out


def _number(value: float, fmt: str) -> str:
    """``value`` formatted, without the sign of a value that rounds to zero."""
    text = f"{value:{fmt}}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def table(summaries: dict[str, dict[str, dict[str, float]]], n_uavs: int) -> str:
    """Markdown: one row per measure, one column per policy, 'median [p10, p90]'."""
    names = list(summaries)
    lines = ["| measure | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for row in rows(n_uavs):
        cells = []
        for name in names:
            s = {k: _number(v, row.fmt) for k, v in summaries[name][row.label].items()}
            cells.append(f"{s['median']} [{s['p10']}, {s['p90']}]")
        lines.append(f"| {row.label} | " + " | ".join(cells) + " |")
    pcrb = [f"{summaries[n]['mean trace(PCRB)']['mean']:.4f}" for n in names]
    lines.append("| mean trace(PCRB) | " + " | ".join(pcrb) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8, help="K episodes (seeds 10000..)")
    parser.add_argument(
        "--policies",
        nargs="+",
        default=DEFAULT_POLICIES,
        help="baseline names, shipped policy names or checkpoint paths",
    )
    parser.add_argument("--slots", type=int, default=100, help="T slots per episode")
    parser.add_argument("--scenario", default="paper", help="named scenario (paper)")
    parser.add_argument("--json", type=Path, metavar="OUT", help="also write the summary here")
    args = parser.parse_args()
    cfg = load_config(None, [f"slots={args.slots}"], scenario=args.scenario)
    summaries = {
        name: summarise(play(name, cfg, args.episodes), cfg.n_uavs) for name in args.policies
    }
    print(
        f"{args.episodes} episodes x {cfg.slots} slots, seeds {FIRST_SEED}.."
        f"{FIRST_SEED + args.episodes - 1}, N = {cfg.n_uavs}; median [10 %, 90 %]\n"
    )
    print(table(summaries, cfg.n_uavs))
    if args.json is not None:
        meta = {
            "episodes": args.episodes,
            "slots": cfg.slots,
            "first_seed": FIRST_SEED,
            "n_uavs": cfg.n_uavs,
            "scenario": cfg.scenario,
        }
        args.json.write_text(json.dumps({**meta, "policies": summaries}, indent=2) + "\n")


if __name__ == "__main__":
    main()
