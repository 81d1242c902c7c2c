"""``swarm-isac serve``: the mission service (REST API, live stream, dashboard)."""

from __future__ import annotations

import argparse
import socket
from pathlib import Path

from swarm_isac.cli.common import UserError, add_command

DEMO_VEHICLES = 2
DEMO_SLOTS = 100


def port_number(text: str) -> int:
    value = int(text)
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be in 1..65535, got {text}")
    return value


def register(sub: argparse._SubParsersAction) -> None:
    from api.settings import DEFAULT_HOST, DEFAULT_PORT

    parser = add_command(
        sub,
        "serve",
        run,
        help="run the mission service: REST API, WebSocket stream and dashboard",
        description="Serve the mission API under /api/v1 (OpenAPI docs at /docs) and the live "
        "dashboard at /. Missions and telemetry are kept in DATA_DIR/missions.sqlite3 (or "
        "$SWARM_ISAC_DATABASE_URL). The bearer token is $SWARM_ISAC_API_TOKEN or "
        "DATA_DIR/api-token, generated and printed on the first start.",
    )
    parser.add_argument("--host", default=DEFAULT_HOST, help=f"bind address ({DEFAULT_HOST})")
    parser.add_argument(
        "--port", type=port_number, default=DEFAULT_PORT, help=f"TCP port ({DEFAULT_PORT})"
    )
    parser.add_argument(
        "--data-dir",
        type=Path,
        help="state folder ($SWARM_ISAC_DATA_DIR or ~/.local/share/swarm-isac)",
    )
    parser.add_argument(
        "--demo",
        action="store_true",
        help=f"also start a {DEMO_SLOTS}-slot mission on {DEMO_VEHICLES} built-in stub vehicles "
        "with the default policy (the best shipped one for N = 2 on the paper scenario, else "
        "mpc-zf), and print the token",
    )


def check_port_free(host: str, port: int) -> None:
    """UserError now, before anything starts, if the address is taken."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((host, port))
        except OSError as err:
            raise UserError(
                f"--host/--port: cannot listen on {host}:{port}: {err.strerror}; "
                "choose another with --port"
            ) from None


def open_service(data_dir: Path | None):
    """The Service, or a UserError naming the data directory or the database URL."""
    from sqlalchemy.exc import SQLAlchemyError

    from api.service import Service
    from api.settings import ServiceSettings

    settings = ServiceSettings.from_env(data_dir)
    try:
        return Service(settings)
    except OSError as err:
        raise UserError(f"--data-dir {settings.data_dir}: {err.strerror or err}") from None
    except SQLAlchemyError as err:
        raise UserError(
            f"database {settings.database_url} (SWARM_ISAC_DATABASE_URL): "
            f"{type(err).__name__}: {err.args[0] if err.args else err}"
        ) from None


def run(args: argparse.Namespace) -> int:
    import uvicorn

    from api.app import create_app
    from api.schemas import MissionCreate

    check_port_free(args.host, args.port)
    service = open_service(args.data_dir)
    shown_host = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
    url = f"http://{shown_host}:{args.port}/"
    if service.interrupted_ids:
        print(
            f"marked {len(service.interrupted_ids)} mission(s) left flying by the last run "
            f"interrupted: {service.interrupted_ids}"
        )
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(f"note: listening on {args.host}, reachable from other machines")
    if service.token_created:
        print(
            f"API token (generated now, stored in {service.settings.data_dir / 'api-token'}, "
            f"not shown again): {service.token}"
        )
    if args.demo:
        row = service.manager.start(
            MissionCreate.model_validate(  # no policy: the default
                {"vehicles": {"stub": DEMO_VEHICLES}, "slots": DEMO_SLOTS}
            )
        )
        print(
            f"demo: mission {row.id} flying {row.request['policy']!r} on {DEMO_VEHICLES} "
            "stub vehicles"
        )
        if not service.token_created:
            print(f"API token: {service.token}")
        print(f"open (token included): {url}#token={service.token}")
    for line in (f"dashboard: {url}", f"API docs:  {url}docs", "press Ctrl-C to stop"):
        print(line, flush=True)
    try:
        uvicorn.run(create_app(service), host=args.host, port=args.port, log_level="warning")
    finally:
        service.close()
    print("mission service stopped")
    return 0
