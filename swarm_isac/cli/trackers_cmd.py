"""``swarm-isac trackers``: the EKF, IEKF and IMM against the truth models, in one table."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from swarm_isac.cli.common import UserError, add_command, positive_int
from swarm_isac.experiments.trackers import CASES, TRACKERS, compare, write_report
from swarm_isac.policies import BASELINES


def register(sub: argparse._SubParsersAction) -> None:
    cases = "; ".join(f"{c.name}: {c.description}" for c in CASES)
    parser = add_command(
        sub,
        "trackers",
        run,
        help="compare the trackers (EKF, iterated EKF, IMM) on manoeuvring targets",
        description="Fly every case (a target truth model on a scenario) with one policy "
        "and track it with every tracker, on the same seeds. Writes OUT/trackers.csv, "
        "OUT/trackers.md (mean trace(PCRB) with its 95%% CI, position RMSE, position NEES: "
        "3 on average and 95%% of slots under 7.81 for a consistent tracker) and "
        f"OUT/rmse_by_slot.png. Cases: {cases}. Trackers: ekf (the paper's), iekf (3 "
        "Gauss-Newton iterations), imm (constant velocity + coordinated turn), imm-iekf.",
    )
    parser.add_argument("--cases", nargs="+", metavar="CASE", help="cases to run (default: all)")
    parser.add_argument(
        "--trackers",
        nargs="+",
        metavar="TRACKER",
        default=list(TRACKERS),
        help=f"trackers to compare ({', '.join(TRACKERS)}; default: all)",
    )
    parser.add_argument(
        "--policy",
        default="approach-zf",
        help=f"baseline that flies ({', '.join(sorted(BASELINES))})",
    )
    parser.add_argument("--episodes", type=positive_int, default=20, help="episodes per row (20)")
    parser.add_argument("--seed", type=int, default=10000, help="random seed (10000, held out)")
    parser.add_argument(
        "--out", type=Path, default=Path("runs/trackers"), help="output folder (runs/trackers)"
    )


def run(args: argparse.Namespace) -> int:
    known = {c.name: c for c in CASES}
    names = args.cases or list(known)
    for name in names:
        if name not in known:
            raise UserError(f"--cases: unknown case {name!r}; choose from {', '.join(known)}")
    for tracker in args.trackers:
        if tracker not in TRACKERS:
            raise UserError(
                f"--trackers: unknown tracker {tracker!r}; choose from {', '.join(TRACKERS)}"
            )
    if args.policy not in BASELINES:
        raise UserError(
            f"--policy: {args.policy!r} is not a baseline; choose from "
            f"{', '.join(sorted(BASELINES))}"
        )
    cases = tuple(known[n] for n in names)
    with tqdm(
        total=len(cases) * len(args.trackers),
        desc="trackers",
        unit="row",
        file=sys.stderr,
        disable=None,
    ) as bar:
        rows = compare(
            cases,
            args.trackers,
            args.policy,
            args.episodes,
            args.seed,
            on_row=lambda _: bar.update(),
        )
    for row in rows:
        print(
            f"{row['case']:>16} {row['tracker']:>8}: trace(PCRB) {row['mean_pcrb_trace']:.4g}, "
            f"position RMSE {row['position_rmse_m']:.4g} m, NEES mean "
            f"{row['position_nees_mean']:.3g} (median {row['position_nees_median']:.3g}, "
            f"{row['share_nees_under_bound']:.0%} under 7.81): {row['covariance']}"
        )
    for path in write_report(rows, cases, args.out):
        print(f"wrote {path}")
    return 0
