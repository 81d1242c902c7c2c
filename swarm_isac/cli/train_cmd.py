"""``swarm-isac train``: HAPPO / C-HAPPO and its ablations on the paper's system."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm_isac.cli.common import (
    UserError,
    add_command,
    add_config_options,
    config_from_args,
    positive_int,
)
from swarm_isac.config import METHODS, TrainingConfig, build_config, build_training_config


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_command(
        sub,
        "train",
        run,
        help="train c-happo, happo, an ablation (ncl, nkr, nqr) or res-happo; checkpoints "
        "and metrics",
        description="Train the UAV and BS actors with HAPPO. The paper's methods: c-happo "
        "(curriculum + Kronecker + QR), happo (none), ncl / nkr / nqr (c-happo without "
        "curriculum / Kronecker / QR). Beyond the paper: res-happo (actions are residuals on "
        "the model-based approach-zf: beam pointing offsets and power split, waypoint "
        "offsets; geometry observations; see --hp reference, observation). Each episode "
        "plays T slots in each of n_envs parallel envs, then one update. Writes "
        "OUT/metrics.csv (one row per episode), OUT/tensorboard/ and OUT/checkpoint.pt "
        "(every checkpoint_every episodes, at the end and on Ctrl-C); with --hp eval_every=K "
        "also OUT/best.pt, the best actors on validation episodes so far.",
    )
    parser.add_argument("--method", choices=list(METHODS), default="c-happo", help="(c-happo)")
    parser.add_argument("--episodes", type=positive_int, default=240, help="episodes (240)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (0)")
    parser.add_argument("--out", type=Path, help="run folder (runs/train-METHOD-sSEED)")
    parser.add_argument(
        "--hp",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one training hyper-parameter (repeatable), e.g. --hp lr=3e-4; keys: "
        + ", ".join(k for k in TrainingConfig.model_fields if k != "method"),
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue OUT/checkpoint.pt up to --episodes, with the run's stored settings",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_options(parser)


def run(args: argparse.Namespace) -> int:
    from swarm_isac.experiments.heldout import validator
    from swarm_isac.marl.trainer import isac_curriculum, isac_env, train
    from swarm_isac.policies.checkpoint import load_checkpoint

    out = args.out or Path("runs") / f"train-{args.method}-s{args.seed}"
    if args.resume:
        if args.scenario or args.config or args.sets or args.hp:
            raise UserError(
                "--resume uses the run's stored settings: drop --scenario/--config/--set/--hp"
            )
        path = out / "checkpoint.pt"
        if not path.is_file():
            raise UserError(f"--resume: no checkpoint at {path}")
        data = load_checkpoint(path)
        tcfg = TrainingConfig.model_validate(data["training_config"])
        if tcfg.method != args.method or data["seed"] != args.seed:
            raise UserError(
                f"--resume: {path} is a {tcfg.method} run with seed {data['seed']}, not "
                f"{args.method} with seed {args.seed}"
            )
        cfg = build_config(data["system_config"])
    else:
        cfg = config_from_args(args)
        tcfg = build_training_config(args.method, args.hp)
    out.mkdir(parents=True, exist_ok=True)
    cfg.save(out / "config.yaml")
    (out / "training.yaml").write_text(
        "\n".join(f"{k}: {v}" for k, v in tcfg.model_dump().items()) + "\n"
    )
    rows = train(
        isac_env(cfg, tcfg),
        tcfg,
        args.episodes,
        args.seed,
        out=out,
        resume=args.resume,
        curriculum=isac_curriculum(cfg, tcfg),
        system_cfg=cfg,
        progress=not args.no_progress,
        validate=validator(cfg, tcfg.eval_episodes) if tcfg.eval_every else None,
    )
    last = rows[-1]
    print(
        f"{args.method} seed {args.seed}: {len(rows)} episodes, last return "
        f"{last['return']:.4g}, trace(PCRB) {last['pcrb_trace']:.4g}, violation rate "
        f"{last['violation_rate']:.1%}, level {int(last['level'])}, "
        f"{last['wall_s']:.0f} s this session"
    )
    best = ", " + str(out / "best.pt") if (out / "best.pt").is_file() else ""
    print(f"wrote {out / 'metrics.csv'}, {out / 'checkpoint.pt'}{best}, {out / 'tensorboard'}")
    return 0
