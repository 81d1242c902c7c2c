"""``swarm-isac replay``: score external UAV positions and beams under this model."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from swarm_isac.cli.common import UserError, add_command
from swarm_isac.experiments.replay import ReplayError, replay


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_command(
        sub,
        "replay",
        run,
        help="score a JSON sequence of UAV positions and beams (SPEC.md replay format)",
        description="Score any externally designed sequence of UAV positions and beams. "
        "Input: {config?, fading: 'los' | {seed}, evaluate_at: 'predicted' | 'true', "
        "measurement_seed, slots: [{uav_positions: N x 3, beams: {re, im}: M x (N+1)}]}; "
        "a config with K targets takes M x (N+K) beams and reports each target. "
        "Positions are applied as given, beams are power-normalised. Output: per-slot "
        "SINRs (linear), fused CRBs and trace(PCRB), their mean and the violation rate.",
    )
    parser.add_argument("input", type=Path, help="input JSON file")
    parser.add_argument("--out", type=Path, help="output JSON file (default: stdout)")


def run(args: argparse.Namespace) -> int:
    try:
        data = json.loads(args.input.read_text())
    except OSError as err:
        raise UserError(f"{args.input}: {err.strerror}") from None
    except json.JSONDecodeError as err:
        raise UserError(f"{args.input}: not valid JSON ({err})") from None
    try:
        result = replay(data)
    except ReplayError as err:
        raise UserError(str(err)) from None
    text = json.dumps(result, indent=2)
    if args.out is None:
        print(text)
    else:
        args.out.write_text(text + "\n")
        print(
            f"mean trace(PCRB) {result['mean_pcrb_trace']:.6g}, violation rate "
            f"{result['violation_rate']:.1%}; wrote {args.out}"
        )
    return 0
