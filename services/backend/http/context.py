"""What request handlers share: settings, store, metrics, the bus for commands, the live-stream hub."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from flask import current_app

from services.backend.basemaps.catalogue import Catalogue
from services.backend.config import BackendSettings
from services.backend.metrics import Metrics
from services.backend.security.principals import TokenCache
from services.backend.security.ratelimit import Backoff
from services.backend.store.database import Store

if TYPE_CHECKING:
    from services.backend.live.hub import StreamHub
    from shared.bus import Bus

EXTENSION = "inus_backend"


@dataclass
class Limits:
    """Login back-off: failures per (user name, address) and per address; successes never count."""

    pairs: Backoff
    addresses: Backoff

    @classmethod
    def from_settings(cls, settings: BackendSettings) -> Limits:
        """Limits as configured."""

        def backoff(free: int) -> Backoff:
            return Backoff(free, settings.login_backoff_s, settings.login_backoff_max_s, settings.login_window_s)

        return cls(backoff(settings.login_max_failures), backoff(settings.login_max_failures_per_ip))


@dataclass
class BackendContext:
    """Everything a request may need; one per application."""

    settings: BackendSettings
    store: Store
    metrics: Metrics
    hub: StreamHub
    bus: Bus | None = None
    limits: Limits = field(init=False)
    token_cache: TokenCache = field(init=False)
    basemaps: Catalogue = field(init=False)
    bus_problem: Callable[[], str | None] = field(default=lambda: None)
    ingest_pending: Callable[[], int] = field(default=lambda: 0)
    zones_changed: Callable[[], None] = field(default=lambda: None)

    def __post_init__(self) -> None:
        self.limits = Limits.from_settings(self.settings)
        self.token_cache = TokenCache(self.settings.token_cache_s)
        self.basemaps = Catalogue(self.settings.basemap_dirs)


def ctx() -> BackendContext:
    """The context of the current application."""
    context: BackendContext = current_app.extensions[EXTENSION]
    return context
