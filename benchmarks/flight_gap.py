"""The flight gap: the same mission predicted offline and flown, side by side.

For each policy, geometry and N, one mission (policy, geometry, seed) is

- ``ideal``: predicted offline with the paper's vehicles (at each waypoint at once);
- ``model``: predicted offline in the mission's own system (its link's vehicle response model
  and target standoff): what ``swarm-isac mission --link kinematic`` flies;
- ``stub-xS``: flown on the built-in stub vehicles over MAVLink at speed-up S (and mission
  time scale S), for every ``--speedup``;
- ``sitl-xS``: flown on ArduCopter SITL when ``ARDUPILOT_SITL_BIN`` names a binary.

Per run: mean trace(PCRB), the share of UAV-slots under gamma_min, the mean tracking error
(distance from the waypoint sent at the slot's end), the closest approach of a UAV to a
target, the ratio of the flown trace to the ``model`` and ``ideal`` predictions, and how far
the flown path parted from the ``model``'s (the largest distance of a UAV from where the
model had it, after 5 slots and over the whole mission). Rows go to ``--out`` (CSV) and a
markdown table to stdout.

    python benchmarks/flight_gap.py                                  # the default table
    python benchmarks/flight_gap.py --policies mpc-zf --geometries issue --n-uavs 2 \\
        --speedup 1 4 --slots 60 --seed 3
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.swarm import StubSwarm  # noqa: E402
from swarm_isac.config import parse_sets  # noqa: E402
from swarm_isac.experiments.rollout import rollout  # noqa: E402
from swarm_isac.mission.runner import MissionRunner  # noqa: E402
from swarm_isac.mission.spec import MissionSpec  # noqa: E402
from swarm_isac.policies import default_policy, load  # noqa: E402

# geometry -> (scenario, targets or None); "issue" is issue 23's own mission
GEOMETRIES = {
    "issue": ("paper", [{"start_position_m": [180, 90, 70], "start_velocity_mps": [-2, 0, 0]}]),
    "paper": ("paper", None),
    "far-target": ("far-target", None),
    "off-axis": ("paper", [{"start_position_m": [150, 80, 80], "start_velocity_mps": [1, -1, 0]}]),
    "family-a": ("any-target", None),
    "family-b": ("any-target", None),
}
FAMILY_SEED_SHIFT = {"family-a": 0, "family-b": 1}  # the any-target draw follows the seed
FIELDS = ("policy", "geometry", "n_uavs", "how", "vehicle_response", "mean_pcrb_trace",
          "violation_rate", "tracking_error_m", "closest_approach_m", "ratio_to_model",
          "ratio_to_ideal", "parted_m_slot5", "parted_m_max", "wall_s")  # fmt: skip
PARTED_SLOT = 5  # parted_m_slot5: after this many slots


def mission_spec(args, policy: str, geometry: str, n: int, **kw) -> MissionSpec:
    scenario, targets = GEOMETRIES[geometry]
    return MissionSpec(
        policy=policy, scenario=scenario, targets=targets, slots=args.slots,
        seed=args.seed + FAMILY_SEED_SHIFT.get(geometry, 0), config=parse_sets(args.set),
        plan_ahead=args.plan_ahead, **kw,
    )  # fmt: skip


def offline(spec: MissionSpec, ideal: bool) -> dict:
    """The mission's episode in the environment core (its config; ideal: the paper's
    vehicles)."""
    cfg = spec.check()
    if ideal:
        cfg = cfg.model_copy(update={"vehicle_response": "ideal"})
    rec = rollout(load(spec.policy, cfg, spec.seed), cfg, episodes=1, seed=spec.seed)
    waypoint_gap = np.nan  # the offline vehicles report where the model flew them
    return {
        "vehicle_response": cfg.vehicle_response,
        "mean_pcrb_trace": float(rec.pcrb_trace.mean()),
        "violation_rate": rec.violation_rate(cfg.gamma_min),
        "tracking_error_m": waypoint_gap,
        "closest_approach_m": rec.closest_target_approach_m(),
        "positions_m": rec.uav_positions[0, 1:],  # (T, N, 3) at the slots' ends
    }


def flown(spec: MissionSpec) -> dict:
    runner = MissionRunner(spec)
    summary = runner.run()
    if summary["state"] != "completed":
        raise RuntimeError(f"mission {summary['state']}: {summary['reason']}")
    return {
        "vehicle_response": summary["vehicle_response"],
        "mean_pcrb_trace": summary["mean_pcrb_trace"],
        "violation_rate": summary["violation_rate"],
        "tracking_error_m": summary["tracking_error_m_mean"],
        "closest_approach_m": summary["closest_target_approach_m"],
        "positions_m": np.array([r["uav_positions"] for r in runner.records], dtype=float),
    }


def on_stub(args, policy: str, geometry: str, n: int, speedup: float) -> dict:
    with StubSwarm(n, speedup=speedup) as swarm:
        spec = mission_spec(args, policy, geometry, n, vehicles=swarm.connection_strings,
                            link="mavlink", time_scale=speedup)  # fmt: skip
        return flown(spec)


def on_sitl(args, policy: str, geometry: str, n: int, speedup: float) -> dict:
    from tests.mission.ardupilot_sitl import HOMES, Copter, free_instances

    with tempfile.TemporaryDirectory() as tmp:
        copters = []
        try:
            for i, instance in enumerate(free_instances(n)):
                home = HOMES[i] if i < len(HOMES) else (HOMES[0][0] - 9e-5 * i, *HOMES[0][1:])
                copters.append(Copter(instance, i + 1, home, Path(tmp) / f"c{i}", speedup))
            for c in copters:
                c.wait_listening(30.0)
            spec = mission_spec(
                args, policy, geometry, n, vehicles=[c.connection for c in copters],
                link="mavlink", time_scale=speedup, ready_timeout_s=120.0,
            )  # fmt: skip
            return flown(spec)
        finally:
            for c in copters:
                c.stop()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policies", nargs="+", default=["hover-zf", "approach-zf", "mpc-zf",
                        "default"], help="baselines, shipped names, or default (what a mission "
                        "flies when it names none)")  # fmt: skip
    parser.add_argument("--geometries", nargs="+", default=list(GEOMETRIES), choices=GEOMETRIES)
    parser.add_argument("--n-uavs", nargs="+", type=int, default=[2, 4])
    parser.add_argument("--slots", type=int, default=60)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--speedup", nargs="+", type=float, default=[5.0],
                        help="stub (and SITL) speed-ups to fly at")  # fmt: skip
    parser.add_argument("--no-stub", action="store_true", help="offline predictions only")
    parser.add_argument(
        "--fly", nargs="+", metavar="POLICY",
        help="fly only these of --policies on the stub and SITL (default: all)",
    )  # fmt: skip
    parser.add_argument("--set", action="append", metavar="KEY=VALUE",
                        help="a mission config override (repeatable), e.g. "
                        "waypoint_command=lead")  # fmt: skip
    parser.add_argument("--no-plan-ahead", dest="plan_ahead", action="store_false",
                        help="flights plan each slot after the one before ends (MissionSpec "
                        "plan_ahead false)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=Path("runs/flight-gap.csv"))
    args = parser.parse_args()
    sitl = os.environ.get("ARDUPILOT_SITL_BIN")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, FIELDS)
        writer.writeheader()
        for n in args.n_uavs:
            for geometry in args.geometries:
                for name in args.policies:
                    base = mission_spec(args, "hover-zf", geometry, n, vehicles=["k"] * n,
                                        link="kinematic")  # fmt: skip
                    policy = default_policy(base.check()) if name == "default" else name
                    if name == "default" and policy in args.policies:
                        print(f"default is {policy} for {geometry}, N = {n}: flown above")
                        continue
                    spec = base.model_copy(update={"policy": policy})
                    runs = [("ideal", offline, (spec, True)), ("model", offline, (spec, False))]
                    flies = not args.no_stub and (args.fly is None or name in args.fly)
                    flies = flies or (name == "default" and args.fly is not None)
                    for s in args.speedup if flies else []:
                        runs.append((f"stub-x{s:g}", on_stub, (args, policy, geometry, n, s)))
                        if sitl:
                            runs.append((f"sitl-x{s:g}", on_sitl, (args, policy, geometry, n, s)))
                    predicted, paths = {}, {}
                    for how, run, run_args in runs:
                        start = time.monotonic()
                        result = run(*run_args)
                        predicted.setdefault(how, result["mean_pcrb_trace"])
                        paths[how] = result.pop("positions_m")
                        result.update(
                            parted(paths[how], paths["model"])
                            if how != "ideal"
                            else {"parted_m_slot5": np.nan, "parted_m_max": np.nan}
                        )
                        trace = result["mean_pcrb_trace"]
                        row = {"policy": policy, "geometry": geometry, "n_uavs": n, "how": how,
                               **result, "wall_s": round(time.monotonic() - start, 1),
                               "ratio_to_model": trace / predicted.get("model", np.nan),
                               "ratio_to_ideal": trace / predicted["ideal"]}  # fmt: skip
                        writer.writerow(row)
                        fh.flush()
                        print(" | ".join(_fmt(row[f]) for f in FIELDS), flush=True)
    print(f"wrote {args.out}")


def parted(flown_m: np.ndarray, model_m: np.ndarray) -> dict:
    """How far a path (T, N, 3) m parted from the model's: the largest UAV distance after
    ``PARTED_SLOT`` slots and over all the slots both have."""
    t = min(len(flown_m), len(model_m))
    gap = np.linalg.norm(flown_m[:t] - model_m[:t], axis=-1).max(axis=-1)  # (t,)
    return {"parted_m_slot5": float(gap[PARTED_SLOT - 1]) if t >= PARTED_SLOT else np.nan,
            "parted_m_max": float(gap.max()) if t else np.nan}  # fmt: skip


def _fmt(value) -> str:
    if isinstance(value, float):
        return "-" if not np.isfinite(value) else f"{value:.4g}"
    return str(value)


if __name__ == "__main__":
    main()
