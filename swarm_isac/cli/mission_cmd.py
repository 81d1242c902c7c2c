"""``swarm-isac mission``: fly a whole tracking mission from the command line."""

from __future__ import annotations

import argparse
import json
import sys
import threading
from pathlib import Path

from swarm_isac.cli.common import (
    DEFAULT_POLICY_HELP,
    POLICY_HELP,
    UserError,
    add_command,
    add_config_options,
    chosen_policy,
    config_from_args,
    given_config,
    positive_float,
    positive_int,
)
from swarm_isac.mission.links.connection import check_connection
from swarm_isac.mission.links.forward import parse_forward
from swarm_isac.mission.links.tlog import find_tlogs
from swarm_isac.mission.spec import MissionSpec, MissionState
from swarm_isac.mission.telemetry import summarise_mission, write_mission_csv
from swarm_isac.policies import FALLBACK_POLICY


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_command(
        sub,
        "mission",
        run,
        help="fly a tracking mission with real (or stub) vehicles; per-slot CSV and summary",
        description="Connect to one vehicle per --vehicle (N = their number), take off, fly "
        "to the configured start positions, run the policy for T slots while the BS beams, "
        "senses and tracks the (simulated) target, then return and land. Every position "
        "target passes the safety filter (speed, separation, geofence, altitude floor). "
        "Writes OUT/telemetry.csv, OUT/summary.json and one MAVLink log per vehicle, "
        "OUT/vehicle-I.tlog. With stub vehicles run at "
        "`swarm-isac sim --speedup X`, pass --time-scale X.",
    )
    parser.add_argument(
        "--vehicle",
        dest="vehicles",
        action="append",
        required=True,
        metavar="CONN",
        help="connection string, repeat per vehicle: udpout:HOST:PORT, udpin:HOST:PORT, "
        "tcp:HOST:PORT, /dev/ttyUSB0,57600; with --link kinematic any label",
    )
    parser.add_argument(
        "--policy",
        help=f"{POLICY_HELP}; {DEFAULT_POLICY_HELP}. A mission's system flies its link's "
        "vehicles (arducopter for mavlink and kinematic, px4 for mavsdk)",
    )
    parser.add_argument("--link", choices=("mavlink", "mavsdk", "kinematic"), default="mavlink")
    parser.add_argument(
        "--slots", type=positive_int, help="slots T (default: the configuration's, 100)"
    )
    parser.add_argument(
        "--time-scale", type=positive_float, default=1.0, help="mission/wall time factor (1)"
    )
    parser.add_argument(
        "--slot-period", type=positive_float, default=1.0, help="wall s per slot at scale 1 (1)"
    )
    parser.add_argument(
        "--no-plan-ahead",
        dest="plan_ahead",
        action="store_false",
        help="plan each slot's commands after the slot before it ends (the vehicles hold "
        "meanwhile), not before from their predicted states (mavlink and mavsdk links)",
    )
    parser.add_argument("--heartbeat-timeout", type=positive_float, default=3.0, metavar="S")
    parser.add_argument(
        "--ready-timeout",
        type=positive_float,
        default=60.0,
        metavar="S",
        help="wall s to wait for every vehicle's EKF origin, position and pre-arm checks (60)",
    )
    parser.add_argument("--on-vehicle-lost", choices=("continue", "return_all"), default="continue")
    parser.add_argument(
        "--geofence",
        type=geofence_box,
        metavar="XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX",
        help="the box every command stays in, m in the BS frame (ENU, z up; default "
        "-1000,-1000,0,1000,1000,300): set it to the site's before a real flight; with a "
        "leading minus write --geofence=-200,-200,0,200,200,120",
    )
    parser.add_argument("--signing-key", help="sign every command (MAVLink 2; --link mavlink)")
    parser.add_argument(
        "--forward",
        action="append",
        default=[],
        type=forward_target,
        metavar="udpout:HOST:PORT",
        help="mirror every vehicle's MAVLink to this endpoint (QGroundControl, MAVProxy; "
        "watch-only), with each tracked target's estimate as ADSB_VEHICLE (TGT1, ...: "
        "the intruder on the map), repeatable; --link mavlink or mavsdk",
    )
    parser.add_argument(
        "--target-vehicle",
        dest="target_vehicles",
        action="append",
        default=[],
        metavar="CONN",
        help="a MAVLink vehicle that is a target (pymavlink connection string): its "
        "GLOBAL_POSITION_INT is a true target, instead of the configuration's motion model; "
        "listened to, never commanded. Repeatable with --set tracker=gm-phd (or --scenario "
        "intruders), which is told nothing of them and finds them; ekf and imm take one",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="measurement, fading and any-target geometry seed (0)"
    )
    parser.add_argument("--out", type=Path, help="output folder (runs/mission-POLICY)")
    parser.add_argument("--json", action="store_true", help="print the summary as the last line")
    add_config_options(parser)


def geofence_box(text: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """argparse type: 'xmin,ymin,zmin,xmax,ymax,zmax' (m) -> (min corner, max corner)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 6:
        raise argparse.ArgumentTypeError(
            f"expected XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX (m, six numbers), got {text!r}"
        )
    return tuple(values[:3]), tuple(values[3:])


def check_connections(args: argparse.Namespace) -> None:
    """Refuse a malformed --vehicle or --target-vehicle before anything is opened, naming
    each one (a kinematic mission's vehicles are labels: anything goes)."""
    given = [] if args.link == "kinematic" else [("--vehicle", v) for v in args.vehicles]
    given += [("--target-vehicle", v) for v in args.target_vehicles]
    errors = []
    for option, text in given:
        try:
            check_connection(text)
        except ValueError as err:
            errors.append(f"{option}: {err}")
    if errors:
        raise UserError("; ".join(errors))


def forward_target(text: str) -> str:
    """argparse type: a forward target, ``udpout:HOST:PORT``."""
    try:
        parse_forward(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


class ProgressLine:
    """MissionListener for a terminal: state changes and the vehicles' phase changes as
    lines, slots on one live line."""

    def __init__(self, slots: int) -> None:
        self.slots = slots
        self.live = sys.stderr.isatty()
        self.phases: list[str] = []

    def _line(self, text: str) -> None:
        end = "\n" if not self.live else "\x1b[K\n"
        print(f"\r{text}", end=end, file=sys.stderr, flush=True)

    def on_state(self, state: MissionState, reason: str) -> None:
        self._line(f"[{state.value}] {reason}")

    def on_vehicles(self, reports: list[dict]) -> None:
        """A line when a vehicle's phase changes: "vehicles: 0 landing (12.3 m), 1 landed"."""
        phases = [r["phase"] for r in reports]
        if phases == self.phases:
            return
        self.phases = phases
        parts = [
            f"{r['id']} {r['phase']}"
            + ("" if r["height_m"] is None else f" ({r['height_m']:.1f} m)")
            for r in reports
        ]
        self._line(f"vehicles: {', '.join(parts)}")

    def on_slot(self, record: dict) -> None:
        t = record["slot"]
        if not self.live and t % max(1, self.slots // 10) and t != self.slots:
            return
        sinr = [s for s in record["sinr_comm_db"] if s is not None]
        min_sinr = f"{min(sinr):.1f} dB" if sinr else "-"
        lost = sum(v["lost"] for v in record["vehicles"])
        line = (
            f"slot {t}/{self.slots}  trace(PCRB) {record['pcrb_trace']:.4g}  "
            f"min SINR {min_sinr}  lost {lost}"
        )
        print(
            f"\r{line}\x1b[K" if self.live else line,
            end="" if self.live else "\n",
            file=sys.stderr,
            flush=True,
        )


def run(args: argparse.Namespace) -> int:
    from swarm_isac.mission.runner import MissionRunner

    n = len(args.vehicles)
    cfg = config_from_args(args, [f"n_uavs={n}"] + ([f"slots={args.slots}"] if args.slots else []))
    check_connections(args)
    spec = MissionSpec.parse(
        {
            "policy": args.policy or FALLBACK_POLICY,
            "scenario": cfg.scenario,
            "vehicles": args.vehicles,
            "link": args.link,
            "slots": cfg.slots,
            "slot_period_s": args.slot_period,
            "time_scale": args.time_scale,
            "config": given_config(args),  # over the scenario and the mission's defaults
            "heartbeat_timeout_s": args.heartbeat_timeout,
            "ready_timeout_s": args.ready_timeout,
            "on_vehicle_lost": args.on_vehicle_lost,
            "seed": args.seed,
            "plan_ahead": args.plan_ahead,
            "signing_key": args.signing_key,
            "forward": args.forward,
            "target_vehicles": args.target_vehicles,
            **(
                {}
                if args.geofence is None
                else {"geofence_min_m": args.geofence[0], "geofence_max_m": args.geofence[1]}
            ),
        }
    )
    # the default for the system it flies (its link's vehicles), said on stderr
    spec = spec.model_copy(update={"policy": chosen_policy(args.policy, spec.system_config())})
    out = args.out or Path("runs") / f"mission-{spec.policy}"
    runner = MissionRunner(spec, ProgressLine(spec.slots), log_dir=out)
    out.mkdir(parents=True, exist_ok=True)
    result: dict = {}
    done = threading.Event()  # not Thread.join: a join cut by Ctrl-C may report it dead

    def fly() -> None:
        try:
            result.update(runner.run())
        finally:
            done.set()

    # a daemon: after a second Ctrl-C the command may end while its vehicles, already told to
    # return and land, are still on their way
    threading.Thread(target=fly, name="mission", daemon=True).start()
    try:
        while not done.wait(0.2):
            pass
    except KeyboardInterrupt:
        runner.abort("interrupted by the operator (Ctrl-C)")
        try:
            while not done.wait(0.2):
                pass
        except KeyboardInterrupt:
            print(
                "second Ctrl-C: not waiting for the landing (the vehicles were told to return "
                "and land, and fly on without this ground station); writing what was flown",
                file=sys.stderr,
            )
    result = result or summarise_mission(runner)  # the mission as it stands now
    write_mission_csv(runner.records, out / "telemetry.csv")
    (out / "summary.json").write_text(json.dumps(result, indent=2) + "\n")
    runner.cfg.save(out / "config.yaml")
    mean = result["mean_pcrb_trace"]
    print(
        f"mission {result['state']}: {result['slots_flown']} slots, mean trace(PCRB) "
        f"{'-' if mean is None else f'{mean:.4g}'}, violation rate "
        f"{result['violation_rate'] or 0:.1%}, safety interventions "
        f"{result['safety_interventions']}, lost vehicles {result['lost_vehicles']}"
    )
    closest, error = result["closest_target_approach_m"], result["tracking_error_m_mean"]
    print(
        f"vehicles predicted as {result['vehicle_response']}: tracking error "
        f"{'-' if error is None else f'{error:.2f} m'} (mean), closest approach to a target "
        f"{'-' if closest is None else f'{closest:.1f} m'} (standoff "
        f"{result['min_target_standoff_m']:g} m)"
    )
    if (zone := result["closest_no_fly_zone_m"]) is not None:
        print(f"closest to a no-fly zone: {zone:.1f} m (kept: {runner.cfg.zone_clearance_m:g} m)")
    if runner.cfg.tracker == "gm-phd" and result["mean_gospa"] is not None:
        print(
            f"GOSPA (c = {result['gospa_cutoff_m']:g} m): mean {result['mean_gospa']:.4g} m, "
            f"false tracks per slot {result['false_tracks_per_slot']:.3g}, label switches "
            f"{result['label_switches']}"
        )
    for departure in result["out_of_mission"]:
        print(f"out of the mission at slot {departure['slot']}: {departure['reason']}")
    if result["state"] != MissionState.completed.value:
        print(f"reason: {result['reason']}", file=sys.stderr)
    tlogs = "".join(f", {path}" for path in find_tlogs(out).values())
    print(f"wrote {out / 'telemetry.csv'}, {out / 'summary.json'}{tlogs}")
    if args.json:
        print(json.dumps(result))
    return 0 if result["state"] == MissionState.completed.value else 1
