"""Where the service keeps its state and how it is reached: data directory, database, token."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from swarm_isac.policies.shipped import SHIPPED_DIR

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8000


def default_data_dir() -> Path:
    """``$SWARM_ISAC_DATA_DIR``, else ``$XDG_DATA_HOME/swarm-isac`` (``~/.local/share``)."""
    if env := os.environ.get("SWARM_ISAC_DATA_DIR"):
        return Path(env)
    xdg = os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share"
    return Path(xdg) / "swarm-isac"


@dataclass(frozen=True)
class ServiceSettings:
    """Everything the service reads at start-up.

    ``api_token`` None means: use the token file in ``data_dir``, creating it on first start.
    ``max_running_missions`` bounds the missions (and so the stub vehicles) flying at once;
    ``shutdown_timeout_s`` is how long a stopping service waits for aborted missions' vehicles
    to land. ``map_tile_url`` is the dashboard map's optional tile layer, a slippy-map
    template such as ``https://tile.example/{z}/{x}/{y}.png`` (None: the map draws its lat/lon
    grid only, and the page loads nothing from elsewhere).
    """

    data_dir: Path
    database_url: str
    api_token: str | None = None
    policies_dir: Path = SHIPPED_DIR
    max_running_missions: int = 8
    stream_queue_messages: int = 1024
    shutdown_timeout_s: float = 30.0
    map_tile_url: str | None = None

    @classmethod
    def from_env(cls, data_dir: Path | None = None, **overrides) -> ServiceSettings:
        """Settings from the environment (``SWARM_ISAC_DATABASE_URL``, ``SWARM_ISAC_API_TOKEN``,
        ``SWARM_ISAC_POLICIES_DIR``, ``SWARM_ISAC_MAX_RUNNING_MISSIONS``,
        ``SWARM_ISAC_SHUTDOWN_TIMEOUT_S``, ``SWARM_ISAC_MAP_TILE_URL``) with ``data_dir``
        defaulting to ``default_data_dir()``."""
        data_dir = Path(data_dir) if data_dir is not None else default_data_dir()
        url = os.environ.get("SWARM_ISAC_DATABASE_URL") or (
            f"sqlite:///{(data_dir / 'missions.sqlite3').resolve()}"
        )
        policies = os.environ.get("SWARM_ISAC_POLICIES_DIR")
        values = {
            "data_dir": data_dir,
            "database_url": url,
            "api_token": os.environ.get("SWARM_ISAC_API_TOKEN") or None,
            "policies_dir": Path(policies) if policies else SHIPPED_DIR,
        }
        if limit := os.environ.get("SWARM_ISAC_MAX_RUNNING_MISSIONS"):
            values["max_running_missions"] = int(limit)
        if wait := os.environ.get("SWARM_ISAC_SHUTDOWN_TIMEOUT_S"):
            values["shutdown_timeout_s"] = float(wait)
        if tiles := os.environ.get("SWARM_ISAC_MAP_TILE_URL"):
            values["map_tile_url"] = tiles
        values.update(overrides)
        return cls(**values)
