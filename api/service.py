"""One running service: its settings, token, store, metrics and mission manager."""

from __future__ import annotations

from api.auth import TokenAuth, load_or_create_token
from api.details import MissionDetails
from api.metrics import ServiceMetrics
from api.missions import INTERRUPTED_REASON, MissionManager
from api.settings import ServiceSettings
from api.store import Store


class Service:
    """Opening it marks missions left running by a previous instance ``interrupted``."""

    def __init__(self, settings: ServiceSettings) -> None:
        self.settings = settings
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        self.token, self.token_created = load_or_create_token(settings.data_dir, settings.api_token)
        self.auth = TokenAuth(self.token)
        self.store = Store(settings.database_url)
        self.interrupted_ids = self.store.mark_unfinished("interrupted", INTERRUPTED_REASON)
        self.metrics = ServiceMetrics()
        self.manager = MissionManager(self.store, settings, self.metrics)
        self.details = MissionDetails(self.manager, self.store)
        self._closed = False

    def close(self) -> None:
        """Abort live missions (their vehicles return), then release the database; idempotent."""
        if self._closed:
            return
        self._closed = True
        self.manager.close(self.settings.shutdown_timeout_s)
        self.store.close()
