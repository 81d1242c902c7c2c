"""``swarm-isac simulate``: run a policy on a scenario, write CSV, summary and plots."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tqdm import tqdm

from swarm_isac.cli.common import (
    DEFAULT_POLICY_HELP,
    add_command,
    add_config_options,
    chosen_policy,
    config_from_args,
    positive_int,
)
from swarm_isac.config import SystemConfig
from swarm_isac.experiments.rollout import rollout, summarise, write_slots_csv
from swarm_isac.policies import BASELINES, Policy, load, make_policy
from swarm_isac.tracking.consistency import nees_advice


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_command(
        sub,
        "simulate",
        run,
        help="run a policy for K episodes and write per-slot CSV, summary.json and plots",
        description="Run K episodes of a scenario (--scenario; default paper: Table "
        "SystemParameters) with one policy, in one batch. Writes OUT/slots.csv (one row per "
        "episode and slot), OUT/summary.json (mean trace(PCRB) with a 95% CI over "
        "episodes, violation rate, mean return) and three PNG plots.",
    )
    parser.add_argument(
        "--policy",
        help=f"a baseline ({', '.join(sorted(BASELINES))}); {DEFAULT_POLICY_HELP}",
    )
    add_rollout_options(parser, "simulate-POLICY")


def add_rollout_options(parser: argparse.ArgumentParser, default_out: str) -> None:
    """The options ``simulate`` and ``evaluate`` share (what ``run_and_report`` reads)."""
    parser.add_argument("--episodes", type=positive_int, default=20, help="episodes K (20)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (0)")
    parser.add_argument("--out", type=Path, help=f"output folder (runs/{default_out})")
    parser.add_argument("--json", action="store_true", help="print the summary as the last line")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    add_config_options(parser)


def run(args: argparse.Namespace) -> int:
    cfg = config_from_args(args)
    name = chosen_policy(args.policy, cfg)
    # a named policy is a baseline; the default may be a shipped policy made for this system
    policy = make_policy(name, cfg, args.seed) if args.policy else load(name, cfg, args.seed)
    out = args.out or Path("runs") / f"simulate-{name}"
    return run_and_report(policy, name, cfg, args, out)


def run_and_report(
    policy: Policy,
    label: str,
    cfg: SystemConfig,
    args: argparse.Namespace,
    out: Path,
    extra: dict | None = None,
) -> int:
    """Roll ``policy`` out for ``args.episodes`` episodes and write CSV, summary (plus
    ``extra``'s entries) and plots into ``out`` (shared by ``simulate`` and ``evaluate``)."""
    out.mkdir(parents=True, exist_ok=True)
    with tqdm(
        total=cfg.slots,
        desc=f"{label} x{args.episodes}",
        unit="slot",
        file=sys.stderr,
        disable=None,
    ) as bar:
        records = rollout(policy, cfg, args.episodes, args.seed, on_slot=lambda _: bar.update())
    summary = {**summarise(records, cfg, label, args.seed), **(extra or {})}
    write_slots_csv(records, out / "slots.csv")
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    cfg.save(out / "config.yaml")
    plots = []
    if not args.no_plots:
        from swarm_isac.experiments.plots import plot_run  # matplotlib: seconds of import

        plots = plot_run(records, cfg, out, label)
    lo, hi = summary["mean_pcrb_trace_ci95"]
    rho = "rho (objective gospa)" if cfg.objective == "gospa" else "trace(PCRB)"
    print(
        f"{label}: mean {rho} {summary['mean_pcrb_trace']:.4g} "
        f"(95% CI {lo:.4g}..{hi:.4g}) over {args.episodes} episodes, "
        f"violation rate {summary['violation_rate']:.1%}, mean return {summary['mean_return']:.4g}"
    )
    if "per_target_mean_pcrb_trace" in summary:
        traces = ", ".join(f"{v:.4g}" for v in summary["per_target_mean_pcrb_trace"])
        if cfg.objective == "gospa":
            print(f"{cfg.n_targets} target slots, rho = the tracked targets' trace(PCRB) plus "
                  f"GOSPA's missed and false parts; each slot's trace(PCRB): {traces}")  # fmt: skip
        else:
            print(f"{cfg.n_targets} targets, rho = {cfg.objective} of their trace(PCRB): {traces}")
    nees = summary["position_nees_mean"]
    if nees is not None:  # gm-phd: its target slots are not its targets; GOSPA scores it
        print(
            f"tracker {cfg.tracker} on {summary['target_motion']} motion: position RMSE "
            f"{summary['position_rmse_m']:.4g} m, position NEES {nees:.3g} (3 if consistent): "
            f"{nees_advice(nees, cfg)}"
        )
    first = summary["median_first_track_slot"]
    print(
        f"GOSPA (c = {summary['gospa_cutoff_m']:g} m, p = {summary['gospa_p']:g}): mean "
        f"{summary['mean_gospa']:.4g} m, false tracks per slot "
        f"{summary['false_tracks_per_slot']:.3g}, label switches per episode "
        f"{summary['label_switches']:.3g}, median time to the first track "
        f"{'never' if first is None else f'{first:g} slots'} (of "
        f"{summary['targets_entered']} targets, {summary['targets_never_tracked']} never tracked)"
    )
    if "family" in summary:
        fam = summary["family"]
        p10, p50, p90 = fam["pcrb_trace_p10_p50_p90"]
        print(
            f"over the {cfg.scenario} geometries: trace(PCRB) p10 {p10:.4g}, median {p50:.4g}, "
            f"p90 {p90:.4g}, worst decile {fam['worst_decile_pcrb_trace']:.4g}; violations "
            f"per episode: worst {fam['max_episode_violation_rate']:.1%}, "
            f"{fam['share_of_episodes_over_1pct']:.0%} of episodes over 1 %"
        )
    print(f"wrote {out / 'slots.csv'}, {out / 'summary.json'}")
    for path in plots:
        print(f"plot: {path}")
    if args.json:
        print(json.dumps(summary))
    return 0
