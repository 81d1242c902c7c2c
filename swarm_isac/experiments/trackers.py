"""Trackers against truth models: what ``swarm-isac trackers`` measures and writes.

Every case (a truth model on a scenario) is flown with one policy by every tracker, on the
same seeds: the PCRB the policies optimise (mean trace), what the tracker achieved (position
RMSE) and whether its own covariance tells the truth (NEES of position, 3 degrees of
freedom: a consistent tracker averages 3 and keeps 95 % of slots under chi2_3(0.95) = 7.81).
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

from swarm_isac.config import SystemConfig, build_config  # noqa: E402
from swarm_isac.experiments.rollout import mean_ci95, rollout  # noqa: E402
from swarm_isac.policies import make_policy  # noqa: E402
from swarm_isac.tracking.consistency import nees_advice  # noqa: E402

NEES_BOUND_95 = float(stats.chi2.ppf(0.95, 3))


@dataclass(frozen=True)
class Case:
    """A truth model on a scenario: ``sets`` are configuration keys over the preset."""

    name: str
    scenario: str
    sets: dict
    description: str


CASES = (
    Case("paper", "paper", {}, "the paper's constant acceleration (q = 0.1)"),
    Case(
        "turning",
        "turning-target",
        {},
        "turning-target: 4 m/s, a 3 deg/s turn over slots 11-40, trackers' q = 0.001",
    ),
    Case(
        "turning-paper-q",
        "turning-target",
        {"process_noise_intensity": 0.1},
        "the same turn, trackers' q = 0.1 (the paper's)",
    ),
    Case(
        "singer",
        "paper",
        {
            "target_motion": {"model": "singer"},
            "slots": 50,
            "target_start_velocity_mps": [-1, 1, 0],
        },
        "Singer, tau 5 s, sigma 0.1 m/s^2 on each axis, 50 slots (q = 0.1)",
    ),
    Case(
        "waypoints",
        "paper",
        {
            "target_acceleration_mps2": [0.0, 0.0, 0.0],
            "target_motion": {
                "model": "waypoints",
                "waypoints_m": [[60.0, 40.0, 60.0], [10.0, 40.0, 70.0], [10.0, -30.0, 60.0]],
                "speed_mps": 3.0,
            },
        },
        "a scripted path through 3 corners at 3 m/s, then hold (q = 0.1)",
    ),
)
TRACKERS = {
    "ekf": {"tracker": "ekf", "ekf_iterations": 1},
    "iekf": {"tracker": "ekf", "ekf_iterations": 3},
    "imm": {"tracker": "imm", "ekf_iterations": 1},
    "imm-iekf": {"tracker": "imm", "ekf_iterations": 3},
}


def case_config(case: Case, tracker: str) -> SystemConfig:
    """The configuration of ``case`` tracked by ``tracker`` (a key of ``TRACKERS``)."""
    return build_config({"scenario": case.scenario}, {**case.sets, **TRACKERS[tracker]})


def measure_case(case: Case, tracker: str, policy: str, episodes: int, seed: int) -> dict:
    """One row of the comparison, with the per-slot RMSE (T,) under ``rmse_by_slot`` (over
    episodes and targets)."""
    cfg = case_config(case, tracker)
    records = rollout(make_policy(policy, cfg, seed), cfg, episodes, seed)
    err, nees = records.position_error_m(), records.nees(slice(0, 3))
    mean, lo, hi = mean_ci95(records.pcrb_trace.mean(axis=1))
    return {
        "case": case.name,
        "tracker": tracker,
        "policy": policy,
        "episodes": episodes,
        "seed": seed,
        "mean_pcrb_trace": mean,
        "pcrb_ci95_low": lo,
        "pcrb_ci95_high": hi,
        "position_rmse_m": float(np.sqrt(np.mean(err**2))),
        "position_nees_mean": float(nees.mean()),
        "position_nees_median": float(np.median(nees)),
        "share_nees_under_bound": float(np.mean(nees < NEES_BOUND_95)),
        "covariance": nees_advice(float(nees.mean()), cfg),
        "violation_rate": records.violation_rate(cfg.gamma_min),
        "rmse_by_slot": np.sqrt(np.mean(err**2, axis=(0, 2))),
    }


def compare(
    cases: tuple[Case, ...],
    trackers: list[str],
    policy: str,
    episodes: int,
    seed: int,
    on_row: Callable[[dict], None] | None = None,
) -> list[dict]:
    """Every case by every tracker, the same ``episodes`` seeds each."""
    rows = []
    for case in cases:
        for tracker in trackers:
            rows.append(measure_case(case, tracker, policy, episodes, seed))
            if on_row is not None:
                on_row(rows[-1])
    return rows


COLUMNS = (
    "case",
    "tracker",
    "policy",
    "episodes",
    "seed",
    "mean_pcrb_trace",
    "pcrb_ci95_low",
    "pcrb_ci95_high",
    "position_rmse_m",
    "position_nees_mean",
    "position_nees_median",
    "share_nees_under_bound",
    "violation_rate",
    "covariance",
)


def write_report(rows: list[dict], cases: tuple[Case, ...], out: Path) -> list[Path]:
    """OUT/trackers.csv, OUT/trackers.md (the table) and OUT/rmse_by_slot.png."""
    out.mkdir(parents=True, exist_ok=True)
    with (out / "trackers.csv").open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        for row in rows:
            writer.writerow(
                [f"{row[c]:.6g}" if isinstance(row[c], float) else row[c] for c in COLUMNS]
            )
    lines = [
        "| case | tracker | mean trace(PCRB) [95 % CI] | position RMSE (m) | position NEES "
        "mean / median | slots under 7.81 | covariance |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['case']} | {row['tracker']} | {row['mean_pcrb_trace']:.4g} "
            f"[{row['pcrb_ci95_low']:.4g}, {row['pcrb_ci95_high']:.4g}] | "
            f"{row['position_rmse_m']:.4g} | {row['position_nees_mean']:.3g} / "
            f"{row['position_nees_median']:.3g} | {row['share_nees_under_bound']:.0%} | "
            f"{row['covariance']} |"
        )
    described = [f"- **{c.name}**: {c.description}" for c in cases]
    (out / "trackers.md").write_text("\n".join(["\n".join(described), "", *lines]) + "\n")
    fig, axes = plt.subplots(1, len(cases), figsize=(4 * len(cases), 3.2), squeeze=False)
    for ax, case in zip(axes[0], cases, strict=True):
        for row in rows:
            if row["case"] == case.name:
                slots = np.arange(1, row["rmse_by_slot"].size + 1)
                ax.semilogy(slots, row["rmse_by_slot"], label=row["tracker"])
        ax.set_title(case.name)
        ax.set_xlabel("slot")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("position RMSE (m)")
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(out / "rmse_by_slot.png", dpi=120)
    plt.close(fig)
    return [out / "trackers.csv", out / "trackers.md", out / "rmse_by_slot.png"]
