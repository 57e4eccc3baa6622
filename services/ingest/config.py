"""Typed configuration of the ingest service (environment prefix ``INUS_INGEST_``)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import ClassVar

from pydantic import Field, SecretStr
from pydantic_settings import SettingsConfigDict

from shared.settings import FILE_SUFFIX, PlatformSettings, env_name, weakness

logger = logging.getLogger(__name__)


class IngestSettings(PlatformSettings):
    """Where the asset file is, how the WHEP server listens, and how often status is published."""

    model_config = SettingsConfigDict(env_prefix="INUS_INGEST_", extra="forbid", populate_by_name=True)
    secret_fields: ClassVar[frozenset[str]] = frozenset({"whep_token"})

    instance: str = Field(default="0", pattern=r"^[A-Za-z0-9_-]{1,64}$", title="Instance name (presence topic)")
    assets_file: Path = Field(
        default=Path("services/ingest/assets.example.yaml"), title="Asset configuration file (YAML)"
    )
    whep_host: str = Field(default="127.0.0.1", title="WHEP server listen address")
    whep_port: int = Field(default=8889, ge=0, le=65535, title="WHEP server listen port (0: a free one)")
    whep_public_url: str | None = Field(
        default=None, pattern=r"^https?://", title="Base URL viewers reach the WHEP server at (default: bound address)"
    )
    cors_origins: list[str] = Field(
        default_factory=lambda: ["http://127.0.0.1:8080", "http://localhost:8080"],
        title="Web UI origins allowed to call the WHEP endpoints ('*': any)",
    )
    whep_token: SecretStr | None = Field(default=None, title="Bearer token WHEP requests must carry (None: open)")
    ice_servers: list[str] = Field(default_factory=list, title="STUN/TURN URLs for WebRTC (none on a LAN)")
    encoder_threads: int = Field(default=1, ge=1, le=16, title="Threads of each live encoder")
    recordings_dir: Path | None = Field(
        default=None, title="Folder the H.264 cameras are recorded into (None: nothing is recorded)"
    )
    status_interval_s: float = Field(
        default=5.0, gt=0, le=3600, title="Publish every asset's status at least this often"
    )

    def production_problems(self) -> list[str]:
        """A WHEP token that is set but weak (an unset one leaves WHEP open, for the web UI on a closed network)."""
        if self.whep_token is None:
            return []
        reason = weakness(self.whep_token.get_secret_value())
        variable = env_name(type(self), "whep_token")
        return [f"{variable} (or {variable}{FILE_SUFFIX}): refused because {reason}"] if reason else []
