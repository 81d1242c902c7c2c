"""Figures of a run: 3-D trajectories, trace(PCRB) per slot, communication SINR per UAV."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from swarm_isac.config import SystemConfig, linear_to_db  # noqa: E402
from swarm_isac.experiments.rollout import EpisodeRecords  # noqa: E402


def plot_trajectories(rec: EpisodeRecords, cfg: SystemConfig, path: Path, episode: int = 0) -> None:
    """BS, UAV paths, every target's truth and tracker estimate of one episode in 3-D (m)."""
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    bs = np.asarray(cfg.bs_position_m)
    ax.scatter(*bs, marker="^", s=80, color="k", label="BS")
    for n in range(rec.uav_positions.shape[2]):
        p = rec.uav_positions[episode, :, n]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.5, label=f"UAV {n + 1}")
        ax.scatter(*p[0], s=20)
    k = rec.truth.shape[2]
    for j in range(k):
        tr, est = rec.truth[episode, :, j], rec.estimate[episode, :, j]
        name = "target" if k == 1 else f"target {j + 1}"
        ax.plot(tr[:, 0], tr[:, 1], tr[:, 2], "k-", lw=2, label=f"{name} (truth)")
        ax.plot(est[:, 0], est[:, 1], est[:, 2], "r--", lw=1.2, label=f"{name} ({cfg.tracker})")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_zlabel("z up [m]")
    ax.set_title(f"Trajectories, episode {episode}")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_pcrb(rec: EpisodeRecords, path: Path, label: str) -> None:
    """trace(PCRB) per slot: mean over episodes, 5-95 % band, log scale; with K > 1 targets
    also each target's mean."""
    slots = np.arange(1, rec.pcrb_trace.shape[1] + 1)
    fig, ax = plt.subplots(figsize=(7, 4))
    lo, hi = np.percentile(rec.pcrb_trace, [5, 95], axis=0)
    ax.fill_between(slots, lo, hi, alpha=0.25, label="5-95 % of episodes")
    ax.plot(slots, rec.pcrb_trace.mean(axis=0), lw=2, label=f"{label} (mean)")
    k = rec.target_pcrb_trace.shape[2]
    for j in range(k if k > 1 else 0):
        mean_j = rec.target_pcrb_trace[:, :, j].mean(axis=0)
        ax.plot(slots, mean_j, lw=1, ls=":", label=f"target {j + 1} (mean)")
    ax.set_yscale("log")
    ax.set_xlabel("slot t")
    ax.set_ylabel(r"$\rho_t$ = trace(PCRB)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_comm_sinr(rec: EpisodeRecords, cfg: SystemConfig, path: Path) -> None:
    """Communication SINR per UAV in dB: median over episodes, 5-95 % band, gamma_min line."""
    slots = np.arange(1, rec.sinr_comm.shape[1] + 1)
    sinr_db = linear_to_db(rec.sinr_comm)
    fig, ax = plt.subplots(figsize=(7, 4))
    for n in range(sinr_db.shape[2]):
        lo, hi = np.percentile(sinr_db[:, :, n], [5, 95], axis=0)
        (line,) = ax.plot(
            slots,
            np.median(sinr_db[:, :, n], axis=0),
            lw=1.5,
            label=f"UAV {n + 1} (median, 5-95 % band)",
        )
        ax.fill_between(slots, lo, hi, color=line.get_color(), alpha=0.15)
    ax.axhline(cfg.gamma_min_db, color="r", ls="--", label=r"$\gamma_{min}$")
    ax.set_xlabel("slot t")
    ax.set_ylabel("communication SINR [dB]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_run(rec: EpisodeRecords, cfg: SystemConfig, out: Path, label: str) -> list[Path]:
    """All three figures into ``out``; returns their paths."""
    paths = [out / "trajectories_3d.png", out / "pcrb_trace.png", out / "comm_sinr.png"]
    plot_trajectories(rec, cfg, paths[0])
    plot_pcrb(rec, paths[1], label)
    plot_comm_sinr(rec, cfg, paths[2])
    return paths
