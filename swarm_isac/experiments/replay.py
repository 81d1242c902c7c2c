"""Score an external sequence of UAV positions and beams (SPEC.md "Replay format").

Beyond SPEC.md, K targets: a ``config`` with ``targets`` (K of them) takes beams of M x (N+K)
(the UAV beams, then one per target), and each slot's output then lists each target's
sensing SINRs, fused CRB and trace(PCRB) under ``targets`` instead of the single target's
keys; ``pcrb_trace`` is the objective (the sum over targets, or the max).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from swarm_isac.config import ConfigError, build_config, format_validation_error
from swarm_isac.env import IsacCore


class ReplayError(ValueError):
    """Malformed replay input; the message names the offending key."""


class _Beams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    re: list[list[float]]
    im: list[list[float]]


class _Slot(BaseModel):
    model_config = ConfigDict(extra="forbid")
    uav_positions: list[list[float]] = Field(min_length=1)
    beams: _Beams


class _FadingSeed(BaseModel):
    model_config = ConfigDict(extra="forbid")
    seed: int


class ReplayInput(BaseModel):
    model_config = ConfigDict(extra="forbid")
    config: dict[str, Any] = Field(default_factory=dict)
    fading: Literal["los"] | _FadingSeed = "los"
    evaluate_at: Literal["predicted", "true"] = "predicted"
    measurement_seed: int = 0
    geometry_seed: int = Field(
        0,
        description="beyond SPEC.md: under a scenario family (config scenario any-target), "
        "the seed of the target's start, the geometry of episode 0 of simulate/evaluate --seed",
    )
    slots: list[_Slot] = Field(min_length=1)


def _matrix(rows: list[list[float]], shape: tuple[int, int], where: str) -> np.ndarray:
    if len(rows) != shape[0] or any(len(r) != shape[1] for r in rows):
        got = f"{len(rows)} x {len(rows[0]) if rows else 0}"
        raise ReplayError(f"{where}: expected a {shape[0]} x {shape[1]} matrix, got {got}")
    arr = np.asarray(rows, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise ReplayError(f"{where}: every entry must be a finite number (found NaN or inf)")
    return arr


def parse_replay(data: Any) -> tuple[ReplayInput, np.ndarray, np.ndarray]:
    """Validate input -> (model, positions (T, N, 3) m, beams (T, M, N+K) complex)."""
    try:
        spec = ReplayInput.model_validate(data)
    except ValidationError as err:
        raise ReplayError(format_validation_error(err)) from None
    n = len(spec.slots[0].uav_positions)
    cfg = _config(spec, n)
    m, n_beams = cfg.n_antennas, cfg.n_beams
    shape = "(N+1)" if cfg.n_targets == 1 else "(N+K)"
    positions, beams = [], []
    for t, slot in enumerate(spec.slots):
        if len(slot.uav_positions) != n:
            raise ReplayError(
                f"slots[{t}].uav_positions: N mismatch, slot 0 has {n} UAVs, "
                f"this slot {len(slot.uav_positions)}"
            )
        positions.append(_matrix(slot.uav_positions, (n, 3), f"slots[{t}].uav_positions"))
        re = _matrix(slot.beams.re, (m, n_beams), f"slots[{t}].beams.re (M x {shape})")
        im = _matrix(slot.beams.im, (m, n_beams), f"slots[{t}].beams.im (M x {shape})")
        if not np.any(re) and not np.any(im):
            raise ReplayError(f"slots[{t}].beams: all zero, no power to normalise")
        beams.append(re + 1j * im)
    return spec, np.stack(positions), np.stack(beams)


def _config(spec: ReplayInput, n: int):
    base = {k: v for k, v in spec.config.items() if k != "uav_start_positions_m"}
    try:
        return build_config(
            base,
            {
                "n_uavs": n,
                "slots": len(spec.slots),
                "fading": spec.fading != "los",
                "pcrb_evaluate_at": spec.evaluate_at,
            },
        )
    except ConfigError as err:
        raise ReplayError(f"config: {err}") from None


def replay(data: Any) -> dict[str, Any]:
    """Run the replay; returns SPEC.md's output mapping (SINRs linear)."""
    spec, positions, beams = parse_replay(data)
    cfg = _config(spec, positions.shape[1])
    core = IsacCore(cfg, batch=1, seed=spec.geometry_seed)
    core.fading_rng = (
        None if spec.fading == "los" else np.random.default_rng(spec.fading.seed)  # type: ignore[union-attr]
    )
    core.measurement_rng = np.random.default_rng(spec.measurement_seed)
    slots, violations = [], []
    for t in range(len(spec.slots)):
        res = core.step(positions[t][None], beams[t][None])
        links = res.links
        targets = [
            {
                "sinr_bs_sensing": float(links.sinr_bs_sensing[0, k]),
                "sinr_uav_sensing": links.sinr_uav_sensing[0, k].tolist(),
                "crb_fused": links.crb_fused[0, k].tolist(),
                "pcrb_trace": float(res.target_pcrb_trace[0, k]),
            }
            for k in range(cfg.n_targets)
        ]
        comm, rho = links.sinr_comm[0].tolist(), float(res.pcrb_trace[0])
        if cfg.n_targets == 1:  # SPEC.md's slot, its keys in its order
            one = targets[0]
            slots.append(
                {
                    "sinr_bs_sensing": one["sinr_bs_sensing"],
                    "sinr_uav_sensing": one["sinr_uav_sensing"],
                    "sinr_comm": comm,
                    "crb_fused": one["crb_fused"],
                    "pcrb_trace": rho,
                }
            )
        else:
            slots.append({"sinr_comm": comm, "pcrb_trace": rho, "targets": targets})
        violations.append(res.violations[0])
    return {
        "slots": slots,
        "mean_pcrb_trace": float(np.mean([s["pcrb_trace"] for s in slots])),
        "violation_rate": float(np.mean(violations)),
    }
