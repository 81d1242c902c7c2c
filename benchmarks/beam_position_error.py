"""How the model-based beams stand a UAV's position error at transmit time.

mpc-zf flies issue 23's mission (target from (180, 90, 70) m at (-2, 0, 0) m/s, seed 3) in
the mission's system offline; at every slot its beams are redesigned for each
``--designs`` value of ``beam_position_error_m`` (0: plain zero forcing) at the positions
they are steered at, and each set is evaluated on line of sight with the UAVs displaced by
a Gaussian error of each ``--errors`` RMS (3-D). Reported per design: the power left on the
target beam (W, the sensing it costs) and, per error, the 1st percentile of the UAVs'
communication SINR (dB) and the share of UAV-slots under gamma_min and under the design
target gamma_min + 10 dB.

    python benchmarks/beam_position_error.py
    python benchmarks/beam_position_error.py --n-uavs 4 --designs 0 fit 1 --errors 0.242 1
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from swarm_isac.config import linear_to_db  # noqa: E402
from swarm_isac.env.core import IsacCore  # noqa: E402
from swarm_isac.isac import evaluate_links  # noqa: E402
from swarm_isac.mission.spec import MissionSpec  # noqa: E402
from swarm_isac.policies import load  # noqa: E402
from swarm_isac.policies.model_based import line_of_sight, model_beams  # noqa: E402

TARGET = [{"start_position_m": [180, 90, 70], "start_velocity_mps": [-2, 0, 0]}]


def design(value: str) -> float | str:
    return value if value == "fit" else float(value)


def measure(n: int, designs, errors, slots: int, samples: int, seed: int) -> list[str]:
    spec = MissionSpec(
        policy="mpc-zf", scenario="paper", targets=TARGET, slots=slots, seed=seed,
        vehicles=[f"udpin:127.0.0.1:{14550 + i}" for i in range(n)], link="kinematic",
    )  # fmt: skip
    cfg = spec.check()
    policy = load("mpc-zf", cfg, seed)
    policy.reset(seed)
    core = IsacCore(cfg, batch=1, seed=seed)
    rng = np.random.default_rng(seed)
    power = {d: [] for d in designs}
    sinr_db = {(d, e): [] for d in designs for e in errors}
    for _ in range(slots):
        obs = core.observation()
        act = policy.act(obs)
        at = policy.transmit_positions(obs, act.waypoints)
        target = obs.target_estimate[..., :3]
        for d in designs:
            beams, _ = model_beams(
                cfg.model_copy(update={"beam_position_error_m": d}), at, target, "zf",
                policy.sinr_target,
            )  # fmt: skip
            power[d].append(np.sum(np.abs(beams[0, :, n:]) ** 2))
            for e in errors:
                flown = at + rng.normal(0.0, e / np.sqrt(3), (samples, n, 3))
                rep = evaluate_links(
                    cfg, flown, np.repeat(target, samples, 0), np.repeat(beams, samples, 0),
                    line_of_sight(cfg, samples),
                )  # fmt: skip
                sinr_db[(d, e)].append(linear_to_db(rep.sinr_comm).ravel())
        core.step(act.waypoints, act.beams)
    rows = []
    for d in designs:
        cells = [f"{n}", f"{d}", f"{np.mean(power[d]):.3f}"]
        for e in errors:
            v = np.concatenate(sinr_db[(d, e)])
            under = 100 * np.mean(v < cfg.gamma_min_db)
            under_design = 100 * np.mean(v < linear_to_db(policy.sinr_target) - 0.01)
            cells.append(f"{np.percentile(v, 1):.2f} / {under:.2f} / {under_design:.1f}")
        rows.append("| " + " | ".join(cells) + " |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n-uavs", type=int, nargs="+", default=[2, 4])
    parser.add_argument("--designs", type=design, nargs="+", default=[0.0, "fit", 1.0, 2.0],
                        help="beam_position_error_m values to design for (m, or fit)")  # fmt: skip
    parser.add_argument("--errors", type=float, nargs="+", default=[0.242, 1.0, 2.0],
                        help="RMS position errors (3-D, m) to fly the beams under")  # fmt: skip
    parser.add_argument("--slots", type=int, default=60)
    parser.add_argument("--samples", type=int, default=400, help="error draws per slot")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    head = ["N", "beam_position_error_m", "target-beam power (W)"]
    head += [f"error {e} m: SINR p1 (dB) / % < gamma_min / % < design" for e in args.errors]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for n in args.n_uavs:
        for row in measure(n, args.designs, args.errors, args.slots, args.samples, args.seed):
            print(row, flush=True)


if __name__ == "__main__":
    main()
