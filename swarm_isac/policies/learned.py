"""Learned actors as a ``Policy``: checkpoint or shipped folder in, deterministic actions out.

Only this module imports torch, so the baselines stay torch-free. The action is the
Gaussian mean of each actor, decoded exactly as in training (``env.vector.decode_actions``).
A shipped policy is a folder ``policies/<name>/`` with ``manifest.json`` (method, seed,
system configuration, evaluation metrics) and ``policy.pt`` (actors only).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from swarm_isac.config import SystemConfig, TrainingConfig, build_config
from swarm_isac.env.core import Action, Observation, safety_limits
from swarm_isac.env.decoders import ResidualDecoder
from swarm_isac.env.features import observation_vector
from swarm_isac.env.vector import ActionDecoder, beam_decoder, decode_actions
from swarm_isac.policies.actor import Actor
from swarm_isac.policies.checkpoint import load_checkpoint, save_checkpoint
from swarm_isac.provenance import machine

POLICY_FILE = "policy.pt"


def action_decoder(cfg: SystemConfig, tcfg: TrainingConfig) -> ActionDecoder:
    """How the method's raw actions become waypoints and beams: the paper's BS decoders
    (Kronecker / raw W, QR), or residuals on the model-based ``tcfg.reference``."""
    flags = tcfg.flags
    if not flags.residual:
        return beam_decoder(cfg, flags.kronecker, flags.qr, tcfg.kronecker_rank)
    from swarm_isac.policies import make_policy

    return ResidualDecoder(
        make_policy(tcfg.reference, cfg),
        cfg.mx,
        cfg.my,
        cfg.n_beams,
        cfg.power_w,
        tcfg.beam_offset_scale,
        tcfg.log_power_scale,
        tcfg.sinr_shield_db,
    )


class LearnedPolicy:
    """The actors of a trained ISAC checkpoint, acting with their Gaussian means.

    cfg: the system to act in (default: the one trained for); N, Mx and My must match.
    """

    def __init__(self, data: dict[str, Any], name: str, cfg: SystemConfig | None = None):
        if data.get("kind") != "isac":
            raise ValueError(f"policy {name}: not trained on the ISAC environment")
        trained = build_config(data["system_config"])
        self.cfg = cfg or trained
        got = (self.cfg.n_uavs, self.cfg.n_targets, self.cfg.mx, self.cfg.my)
        want = (trained.n_uavs, trained.n_targets, trained.mx, trained.my)
        if got != want:
            raise ValueError(
                f"policy {name}: trained for (n_uavs, targets, mx, my) = {want}, the "
                f"configuration has {got}"
            )
        self.name = name
        self.training = TrainingConfig.model_validate(data["training_config"])
        self.actors = [
            Actor(o, a, self.training.hidden_sizes, self.training.log_std_init)
            for o, a in zip(data["obs_dims"], data["act_dims"], strict=True)
        ]
        for actor, sd in zip(self.actors, data["learner"]["actors"], strict=True):
            actor.load_state_dict(sd)
            actor.eval()
        self.decoder = action_decoder(self.cfg, self.training)
        self.limits = safety_limits(self.cfg)
        self.bs = np.asarray(self.cfg.bs_position_m, dtype=float)

    def reset(self, seed: int | None = None) -> None:
        """Deterministic: nothing to reset."""

    @torch.no_grad()
    def act(self, obs: Observation) -> Action:
        o = torch.as_tensor(observation_vector(obs, self.bs, self.training.observation_kind))
        means = [actor.mean(o).numpy() for actor in self.actors]
        waypoints, beams = decode_actions(obs, means, self.limits, self.decoder)
        return Action(waypoints, beams)


def read_policy(path: Path) -> dict[str, Any]:
    """A checkpoint file, or a shipped folder's ``policy.pt`` (with its manifest)."""
    if path.is_dir():
        if not (path / "manifest.json").is_file():
            raise ValueError(f"policy {path}: folder without manifest.json")
        return load_checkpoint(path / POLICY_FILE)
    return load_checkpoint(path)


def load_learned(path: Path, name: str, cfg: SystemConfig | None = None) -> LearnedPolicy:
    return LearnedPolicy(read_policy(path), name, cfg)


def trained_config(path: Path) -> SystemConfig:
    """The system configuration a checkpoint or shipped policy was trained for."""
    data = read_policy(path)
    if data.get("kind") != "isac":
        raise ValueError(f"policy {path}: not trained on the ISAC environment")
    return build_config(data["system_config"])


def export_policy(
    checkpoint: Path,
    folder: Path,
    evaluation: dict[str, Any],
    extra: dict[str, Any] | None = None,
) -> Path:
    """Ship a checkpoint: ``folder/policy.pt`` (actors and dimensions only, no critic or
    optimiser) and ``folder/manifest.json`` (method, scenario, N, seed, episodes, configs,
    evaluation, the machines and package versions it was trained and exported on
    (``trained_on``, ``exported_on``: ``provenance.machine``), plus ``extra`` entries such
    as the training command and wall time)."""
    data = load_checkpoint(checkpoint)
    folder.mkdir(parents=True, exist_ok=True)
    keep = ("kind", "system_config", "training_config", "seed", "episode", "level")
    slim = {k: data[k] for k in (*keep, "agents", "obs_dims", "act_dims", "state_dim")}
    actors_only = {"actors": data["learner"]["actors"]}
    save_checkpoint(folder / POLICY_FILE, {**slim, "learner": actors_only})
    last = data["metrics"][-1] if data["metrics"] else {}
    manifest = {
        "method": data["training_config"]["method"],
        "scenario": data["system_config"].get("scenario", "paper"),
        "n_uavs": data["system_config"]["n_uavs"],
        "seed": data["seed"],
        "episodes": data["episode"],
        "final_level": data["level"],
        "final_training_metrics": last,
        "evaluation": evaluation,
        "system_config": data["system_config"],
        "training_config": data["training_config"],
        "file": POLICY_FILE,
        "trained_on": data.get("machine", "not recorded (the checkpoint predates it)"),
        "exported_on": machine(),
        **(extra or {}),
    }
    (folder / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    return folder
