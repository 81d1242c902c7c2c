"""Is a change bit for bit? Record every slot of many configurations, then compare two records.

Run ``.venv/bin/python benchmarks/bit_identity.py record BEFORE.npz`` at one commit and
``... record AFTER.npz`` at another (on the same machine: the last bits of a BLAS call may
differ between CPUs), then ``... compare BEFORE.npz AFTER.npz``: it lists every array that
differs in a single bit and exits 1 if any does. The cases cover the paper's defaults and
every option a refactor of the core could touch: each baseline, shipped learned policies at
N = 2, 4, 8, the IMM, Singer truth, the true-state PCRB with initial errors and truth noise,
the IEKF without fading, and the any-target family. Arrays recorded before targets were a
list (no target axis) compare with those after by size, the target axis being one long.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from swarm_isac.config import build_config
from swarm_isac.experiments.rollout import rollout
from swarm_isac.policies import load

CASES = [  # name, configuration keys, policy, episodes
    ("paper-approach", {}, "approach-zf", 4),
    ("paper-hover", {}, "hover-zf", 3),
    ("paper-mrt", {}, "hover-mrt", 3),
    ("paper-random", {}, "random", 2),
    ("paper-mpc", {"slots": 20}, "mpc-zf", 2),
    ("paper-ga", {"slots": 5}, "ga", 1),
    ("n4-res", {"n_uavs": 4, "slots": 30}, "res-happo-paper-n4", 3),
    ("n8-res", {"n_uavs": 8, "slots": 20}, "res-happo-paper-n8", 2),
    ("c-happo", {"slots": 30}, "c-happo-n2", 2),
    (
        "imm",
        {"scenario": "turning-target", "tracker": "imm", "ekf_iterations": 3},
        "approach-zf",
        3,
    ),
    ("singer", {"target_motion": {"model": "singer"}, "slots": 40}, "approach-zf", 3),
    (
        "initerr-true",
        {
            "initial_estimate_error": True,
            "pcrb_evaluate_at": "true",
            "truth_process_noise": True,
            "comm_count_target_leakage": True,
        },
        "hover-zf",
        3,
    ),
    ("any-target", {"scenario": "any-target", "slots": 30}, "res-happo-any-target-n2", 3),
    ("iekf-nofade", {"ekf_iterations": 3, "fading": False}, "approach-zf", 2),
]
FIELDS = (
    "pcrb_trace",
    "reward",
    "sinr_bs_sensing",
    "sinr_uav_sensing",
    "sinr_comm",
    "crb_fused",
    "uav_positions",
    "truth",
    "estimate",
    "covariance",
)


def record(path: str) -> None:
    arrays = {}
    for name, keys, policy, episodes in CASES:
        cfg = build_config(keys)
        records = rollout(load(policy, cfg, seed=7), cfg, episodes, seed=11)
        for field in FIELDS:
            arrays[f"{name}/{field}"] = getattr(records, field)
        print(f"{name}: mean trace(PCRB) {records.pcrb_trace.mean():.6g}", flush=True)
    np.savez(path, **arrays)
    print(f"wrote {len(arrays)} arrays to {path}")


def compare(before: str, after: str) -> int:
    a, b = np.load(before), np.load(after)
    differ = [key for key in a.files if key not in b.files]
    for key in (k for k in a.files if k in b.files):
        x, y = a[key], b[key]
        if x.size != y.size or not np.array_equal(x.reshape(y.shape), y):
            differ.append(key)
            print(f"differs: {key}")
    print(f"{len(a.files) - len(differ)} of {len(a.files)} arrays identical bit for bit")
    return 1 if differ else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("record", help="run every case, write its arrays").add_argument("out")
    cmp = sub.add_parser("compare", help="compare two records bit for bit")
    cmp.add_argument("before")
    cmp.add_argument("after")
    args = parser.parse_args()
    if args.command == "record":
        record(args.out)
        return 0
    return compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
