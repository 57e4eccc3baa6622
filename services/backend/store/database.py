"""The connection to MongoDB: one client, the database, schema setup and a reachability check."""

from __future__ import annotations

import logging
from typing import Any

from pymongo import MongoClient
from pymongo.database import Database
from pymongo.errors import PyMongoError

from services.backend.config import BackendSettings
from services.backend.store.schema import ensure_schema

logger = logging.getLogger(__name__)

Db = Database[dict[str, Any]]


class Store:
    """Owns the MongoDB client; domain modules take ``store.db``."""

    def __init__(self, settings: BackendSettings) -> None:
        self.settings = settings
        self.client: MongoClient[dict[str, Any]] = MongoClient(
            settings.mongo_uri,
            tz_aware=True,
            serverSelectionTimeoutMS=settings.mongo_timeout_ms,
            connectTimeoutMS=settings.mongo_timeout_ms,
            socketTimeoutMS=max(settings.mongo_timeout_ms, 30_000),
            appname=f"inus-backend-{settings.instance}",
        )
        self.db: Db = self.client[settings.database]

    def setup(self) -> None:
        """Create the indexes."""
        ensure_schema(self.db)

    def problem(self) -> str | None:
        """None when the database answers ``ping``, else why not."""
        try:
            self.client.admin.command("ping")
        except PyMongoError as exc:
            return f"{type(exc).__name__}: {exc}"[:300]
        return None

    def close(self) -> None:
        """Close the client."""
        self.client.close()
