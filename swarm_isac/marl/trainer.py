"""The training loop: episodes of B parallel environments, one HAPPO update each.

Per episode k (the paper's Algorithm CHAPPOAlgorithmProcedure): collect B x T slots with
sampled actions; if the curriculum is on and the mean episode return exceeds R_min, move
to the next level; one HAPPO update; log a metrics row (metrics.csv, TensorBoard, the
progress bar); every ``checkpoint_every`` episodes, at the end and after Ctrl-C, write
``checkpoint.pt``. Episode k draws its environment seed and its torch generator from
(seed, k) alone, so a resumed run continues exactly as an uninterrupted one would.
"""

from __future__ import annotations

import csv
import math
import signal
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from swarm_isac.config import SystemConfig, TrainingConfig
from swarm_isac.env.vector import IsacVectorEnv
from swarm_isac.marl.curriculum import Curriculum
from swarm_isac.marl.happo import happo_update
from swarm_isac.marl.learner import Learner, VecMultiAgentEnv
from swarm_isac.policies.checkpoint import load_checkpoint, save_checkpoint
from swarm_isac.policies.learned import action_decoder
from swarm_isac.provenance import machine

TIMING_KEYS = ("steps_per_s", "env_share", "wall_s")
VALIDATION_SCORES = ("pcrb_trace", "violation_rate", "return")
VALIDATION_KEYS = tuple(f"val_{k}" for k in VALIDATION_SCORES)
MAX_VALIDATION_VIOLATIONS = 0.01

Validator = Callable[[dict[str, Any]], dict[str, float]]
"""Scores a checkpoint-format snapshot: {"pcrb_trace", "violation_rate", "return"}."""


def selection_score(scores: dict[str, float], tcfg: TrainingConfig) -> float:
    """Higher is better. ``pcrb``: -trace(PCRB) where the violation rate is at most 1 %
    (else -inf); ``return``: the validation return (the paper's objective)."""
    if tcfg.eval_select == "return":
        return scores["return"]
    if scores["violation_rate"] > MAX_VALIDATION_VIOLATIONS:
        return -math.inf
    return -scores["pcrb_trace"]


def isac_env(cfg: SystemConfig, tcfg: TrainingConfig) -> IsacVectorEnv:
    """The training env of the paper's system, decoding the actions as the method says."""
    return IsacVectorEnv(  # each episode is reset with its own seed: no auto-reset
        cfg,
        tcfg.n_envs,
        action_decoder(cfg, tcfg),
        autoreset=False,
        observation=tcfg.observation_kind,
    )


def isac_curriculum(cfg: SystemConfig, tcfg: TrainingConfig) -> Curriculum | None:
    """The method's curriculum over ``cfg`` (None for happo and ncl)."""
    if not tcfg.flags.curriculum:
        return None
    return Curriculum(cfg, tcfg.reduced_grading(), tcfg.curriculum_levels, tcfg.curriculum_r_min)


def episode_seed(seed: int, episode: int) -> int:
    """The environment seed of episode ``episode`` of a run with seed ``seed``."""
    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])


class _Timed:
    """Wraps an env and adds up the wall time spent in its reset and step."""

    def __init__(self, env: VecMultiAgentEnv) -> None:
        self.env, self.seconds = env, 0.0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    def reset(self, seed):
        t0 = time.perf_counter()
        out = self.env.reset(seed)
        self.seconds += time.perf_counter() - t0
        return out

    def step(self, actions):
        t0 = time.perf_counter()
        out = self.env.step(actions)
        self.seconds += time.perf_counter() - t0
        return out


@contextmanager
def _deferred_interrupt() -> Iterator[list[bool]]:
    """Turn SIGINT and SIGTERM into a flag checked between episodes (a second one interrupts
    now), so Ctrl-C or a scheduler's stop leaves a checkpoint at an episode boundary."""
    flag = [False]
    signals = (signal.SIGINT, signal.SIGTERM)
    previous = [signal.getsignal(s) for s in signals]

    def handler(signum, frame):
        if flag[0]:
            raise KeyboardInterrupt
        flag[0] = True

    try:
        for s in signals:
            signal.signal(s, handler)
    except ValueError:  # not the main thread: leave the signals alone
        yield flag
        return
    try:
        yield flag
    finally:
        for s, old in zip(signals, previous, strict=True):
            signal.signal(s, old)


class RunLog:
    """metrics.csv (one row per episode) and TensorBoard scalars under ``out``."""

    def __init__(self, out: Path, rows: list[dict[str, float]]) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.path = out / "metrics.csv"
        self.writer = SummaryWriter(str(out / "tensorboard"), purge_step=len(rows) or None)
        with self.path.open("w", newline="") as fh:
            if rows:
                w = csv.DictWriter(fh, fieldnames=list(rows[0]))
                w.writeheader()
                w.writerows(rows)

    def add(self, row: dict[str, float]) -> None:
        new = self.path.stat().st_size == 0
        with self.path.open("a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(row))
            if new:
                w.writeheader()
            w.writerow(row)
        for key, value in row.items():
            if key != "episode":
                self.writer.add_scalar(f"train/{key}", value, int(row["episode"]))

    def close(self) -> None:
        self.writer.close()


def train(
    env: VecMultiAgentEnv,
    tcfg: TrainingConfig,
    episodes: int,
    seed: int,
    out: Path | None = None,
    resume: bool = False,
    curriculum: Curriculum | None = None,
    system_cfg: SystemConfig | None = None,
    progress: bool = True,
    validate: Validator | None = None,
) -> list[dict[str, float]]:
    """Train HAPPO on ``env`` until ``episodes`` episodes are done; returns the metrics rows.

    out: run folder (metrics.csv, tensorboard/, checkpoint.pt), None = keep nothing on disk;
    resume: continue from ``out/checkpoint.pt``; curriculum: graded configs to feed the env
    through ``env.set_config``; system_cfg: stored in the checkpoint for ``policies.load``.
    validate: scores a checkpoint-format snapshot of the current actors (deterministic
    episodes on validation seeds); with ``tcfg.eval_every`` > 0 it runs every that many
    episodes, its scores join the metrics row (``val_*``) and the best snapshot so far
    (``tcfg.eval_select``) is kept as ``out/best.pt``.
    """
    torch.set_num_threads(tcfg.torch_threads)
    torch.use_deterministic_algorithms(True)
    torch.manual_seed(seed)
    learner = Learner.build(env.obs_dims, env.act_dims, env.state_dim, tcfg)
    rows: list[dict[str, float]] = []
    ckpt_path = None if out is None else out / "checkpoint.pt"
    evaluating = validate is not None and tcfg.eval_every > 0
    best = {"score": -math.inf}
    if resume:
        if ckpt_path is None or not ckpt_path.exists():
            raise ValueError(f"--resume: no checkpoint at {ckpt_path}")
        data = load_checkpoint(ckpt_path)
        learner.load_state_dict(data["learner"])
        rows = data["metrics"]
        best["score"] = data.get("best_score", -math.inf)
        if curriculum is not None:
            curriculum.level = data["level"]
    if curriculum is not None:
        env.set_config(curriculum.config())
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    log = None if out is None else RunLog(out, rows)
    timed = _Timed(env)

    made_on = machine()  # a run is bit-exact only on this CPU with these packages

    def snapshot() -> dict[str, Any]:
        return {
            "kind": "isac" if system_cfg is not None else "external",
            "machine": made_on,
            "system_config": None if system_cfg is None else system_cfg.model_dump(),
            "training_config": tcfg.model_dump(),
            "seed": seed,
            "episode": len(rows),
            "level": 0 if curriculum is None else curriculum.level,
            "agents": list(env.agents),
            "obs_dims": list(env.obs_dims),
            "act_dims": list(env.act_dims),
            "state_dim": env.state_dim,
            "learner": learner.state_dict(),
            "metrics": rows,
            "best_score": best["score"],
        }

    def checkpoint() -> None:
        if ckpt_path is not None:
            save_checkpoint(ckpt_path, snapshot())

    def validation(episode: int) -> dict[str, float]:
        """The ``val_*`` entries of this episode's row (NaN between evaluations); keeps
        best.pt."""
        if (episode + 1) % tcfg.eval_every:
            return dict.fromkeys(VALIDATION_KEYS, math.nan)
        data = snapshot()
        scores = validate(data)
        score = selection_score(scores, tcfg)
        if score > best["score"]:
            best["score"] = score
            if out is not None:
                save_checkpoint(out / "best.pt", {**data, "episode": episode + 1})
        return {f"val_{k}": float(scores[k]) for k in VALIDATION_SCORES}

    bar = tqdm(
        total=episodes,
        initial=len(rows),
        desc=tcfg.method,
        unit="ep",
        file=sys.stderr,
        disable=not progress or None,
    )
    t_start = time.perf_counter()
    try:
        with _deferred_interrupt() as stop:
            for episode in range(len(rows), episodes):
                t0, env_s0 = time.perf_counter(), timed.seconds
                if tcfg.anneal_lr:  # CleanRL's flag: linearly to 0 over the run's episodes
                    for opt in [*learner.actor_opts, learner.critic_opt]:
                        for group in opt.param_groups:
                            group["lr"] = tcfg.lr * (1.0 - episode / episodes)
                gen = torch.Generator().manual_seed(episode_seed(seed, episode))
                rollout, info = learner.collect(timed, episode_seed(seed, episode), gen)
                episode_return = float(rollout.rewards.sum(0).mean())
                level = tcfg.curriculum_levels if curriculum is None else curriculum.level
                if curriculum is not None and curriculum.observe(episode_return):
                    env.set_config(curriculum.config())
                stats = happo_update(
                    learner.actors,
                    learner.critic,
                    learner.actor_opts,
                    learner.critic_opt,
                    learner.value_norm,
                    rollout,
                    tcfg,
                    gen,
                )
                wall = time.perf_counter() - t0
                steps = rollout.rewards.numel()
                row = {
                    "episode": episode + 1,
                    "level": level,
                    "return": episode_return,
                    **info,
                    **stats,
                    "steps_per_s": steps / wall,
                    "env_share": (timed.seconds - env_s0) / wall,
                }
                if evaluating:
                    row.update(validation(episode))
                row["wall_s"] = time.perf_counter() - t_start
                rows.append(row)
                if log is not None:
                    log.add(row)
                bar.update()
                bar.set_postfix(_postfix(row), refresh=False)
                last = episode + 1 == episodes
                if stop[0] or last or (episode + 1) % tcfg.checkpoint_every == 0:
                    checkpoint()
                if stop[0]:
                    print(
                        f"\ninterrupted after episode {episode + 1}; checkpoint written, "
                        "continue with --resume",
                        file=sys.stderr,
                    )
                    raise KeyboardInterrupt
    finally:
        bar.close()
        if log is not None:
            log.close()
    return rows


def _postfix(row: dict[str, float]) -> dict[str, str]:
    out = {"ret": f"{row['return']:.4g}"}
    if "pcrb_trace" in row:
        out["pcrb"] = f"{row['pcrb_trace']:.3g}"
        out["viol"] = f"{row['violation_rate']:.0%}"
    out["lvl"] = str(int(row["level"]))
    out["sps"] = f"{row['steps_per_s']:.0f}"
    return out
