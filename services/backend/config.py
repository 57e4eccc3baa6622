"""Typed configuration of the back end, read from the environment (``INUS_BACKEND_*``, ``MONGO_URI``)."""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar, Literal

from pydantic import AliasChoices, Field, SecretStr, field_validator, model_validator
from pydantic_settings import SettingsConfigDict

from services.backend.security.passwords import weakness
from shared.settings import FILE_SUFFIX, PlatformSettings, env_name, uri_credentials_problem
from shared.settings import weakness as secret_weakness
from shared.settings.endpoints import http_origin

REPO_ROOT = Path(__file__).resolve().parents[2]

DAY_S = 86_400
DEFAULT_RETENTION_S: dict[str, int] = {
    "localized": 30 * DAY_S,
    "detections": DAY_S,
    "telemetry": 30 * DAY_S,
    "asset_status": 30 * DAY_S,
    "track_updates": 7 * DAY_S,
    "track_points": 30 * DAY_S,
    "tracks": 90 * DAY_S,
    "obstacles": 30 * DAY_S,
    "commands": 365 * DAY_S,
    "command_log": 365 * DAY_S,
    "dead_letters": 7 * DAY_S,
    "object_events": 30 * DAY_S,
    "object_log": 7 * DAY_S,
    "snapshots": 30 * DAY_S,
    "alerts": 365 * DAY_S,
    "alert_log": 365 * DAY_S,
    "clip_log": 365 * DAY_S,
}


class BackendSettings(PlatformSettings):
    """Everything the back end can be told; every field is documented by its title."""

    model_config = SettingsConfigDict(env_prefix="INUS_BACKEND_", extra="forbid", populate_by_name=True)
    secret_fields: ClassVar[frozenset[str]] = frozenset({"admin_password", "mongo_uri", "whep_upstream_token"})

    mode: Literal["development", "production"] = Field(
        default="development",
        validation_alias=AliasChoices("INUS_BACKEND_MODE", "INUS_MODE"),
        title="production refuses weak secrets and the development HTTP server",
    )
    instance: str = Field(default="0", pattern=r"^[A-Za-z0-9_-]{1,64}$", title="Instance name (bus presence)")
    host: str = Field(default="127.0.0.1", title="HTTP listen address")
    port: int = Field(default=8080, ge=0, le=65535, title="HTTP listen port (0: a free one)")
    server: Literal["waitress", "werkzeug"] = Field(
        default="waitress", title="HTTP server: waitress (production) or Werkzeug's threaded development server"
    )
    http_threads: int = Field(default=32, ge=2, le=1024, title="HTTP worker threads (each live stream holds one)")
    mongo_uri: str = Field(
        default="mongodb://127.0.0.1:27017", validation_alias="MONGO_URI", title="MongoDB connection URI"
    )
    startup_timeout_s: float = Field(default=60.0, gt=0, title="How long to wait for the database at start")
    database: str = Field(default="inus", pattern=r"^[A-Za-z0-9_-]{1,63}$", title="Database name")
    mongo_timeout_ms: int = Field(default=3000, ge=100, le=60_000, title="Server selection / socket timeout (ms)")
    retention_s: dict[str, int] = Field(
        default_factory=lambda: dict(DEFAULT_RETENTION_S),
        title="Seconds each collection keeps a document, from its own time; 0 keeps forever; unnamed: default",
    )
    retention_interval_s: float = Field(default=300.0, gt=0, title="How often expired documents are deleted (s)")
    clip_max_s: float = Field(default=600.0, gt=0, le=86_400, title="Longest clip one request may ask for (s)")
    clip_fetch_timeout_s: float = Field(
        default=15.0, gt=0, le=600, title="How long fetching one recorded segment from ingest may take (s)"
    )
    command_timeout_s: float = Field(default=10.0, gt=0, le=3600, title="A command without acknowledgement times out")
    ingest_batch_max: int = Field(default=1000, ge=1, le=20_000, title="Most messages written in one batch")
    ingest_batch_wait_ms: float = Field(default=5.0, ge=0, le=1000, title="How long a batch waits to fill (ms)")
    ingest_receive_maximum: int = Field(
        default=2000, ge=1, le=65535, title="Unacknowledged QoS 1 messages the broker may send the ingest"
    )
    history_interval_s: float = Field(default=1.0, gt=0, title="Telemetry history keeps one sample per asset per ...")
    trajectory_interval_s: float = Field(default=1.0, gt=0, title="Track trajectories keep one point per ...")
    trajectory_max_points: int = Field(default=500, ge=2, le=100_000, title="Most trajectory points in a response")
    page_max: int = Field(default=1000, ge=10, le=10_000, title="Largest page a client may ask for")
    csv_max_rows: int = Field(default=100_000, ge=1, title="Most rows in one CSV export")
    session_ttl_s: int = Field(default=12 * 3600, ge=60, title="Lifetime of a login session token (s)")
    token_cache_s: float = Field(default=2.0, ge=0, le=60, title="How long a checked token is trusted without a lookup")
    login_max_failures: int = Field(
        default=5, ge=1, title="Failed logins per user name and address before that pair must wait (back-off)"
    )
    login_max_failures_per_ip: int = Field(
        default=30, ge=1, title="Failed logins per address, any user name, before that address must wait (back-off)"
    )
    login_backoff_s: float = Field(default=1.0, gt=0, le=3600, title="First back-off wait; it doubles per failure (s)")
    login_backoff_max_s: float = Field(default=300.0, gt=0, le=86_400, title="Longest back-off wait (s)")
    login_window_s: float = Field(
        default=900.0, gt=0, title="Failures are forgotten this long after the back-off ends without another (s)"
    )
    trust_forwarded_for: bool = Field(default=False, title="Take the client address from X-Forwarded-For (proxy)")
    admin_username: str = Field(default="admin", pattern=r"^[A-Za-z0-9_.@-]{1,64}$", title="Initial admin user name")
    admin_password: SecretStr | None = Field(default=None, title="Initial admin password (created when missing)")
    min_password_length: int = Field(default=12, ge=8, le=256, title="Shortest password accepted for a user")
    webui_dir: Path = Field(default=REPO_ROOT / "webui" / "dist", title="Built web workstation served at /")
    basemap_dirs: list[Path] = Field(
        default_factory=lambda: [REPO_ROOT / "basemaps"],
        title="Folders of offline base layers (MBTiles, PMTiles, GeoTIFF files), rescanned as files come and go",
    )
    csp_img_src: list[str] = Field(default_factory=list, title="Extra image sources allowed by the CSP (map tiles)")
    whep_upstream_token: SecretStr | None = Field(
        default=None, title="Bearer token sent to ingest's WHEP endpoints (ingest's INUS_INGEST_WHEP_TOKEN; None: none)"
    )
    ingest_origins: list[str] = Field(
        default_factory=lambda: ["http://127.0.0.1:8889"],
        min_length=1,
        title="Origins (scheme://host:port) of the ingest servers the back end calls for live video and recorded "
        "segments; a camera or segment reported on another is refused, so the upstream token goes nowhere else",
    )
    whep_upstream_timeout_s: float = Field(
        default=10.0, gt=0, le=120, title="Longest wait for ingest's WHEP endpoint to answer a proxied request (s)"
    )
    stream_poll_s: float = Field(default=0.25, gt=0, le=10, title="How often the live stream looks for new entries")
    stream_keepalive_s: float = Field(default=15.0, gt=0, title="Comment sent on an idle live stream every ... (s)")
    stream_gap_grace_s: float = Field(
        default=2.0, ge=0, le=60, title="How long the stream waits for a sequence number still being written"
    )
    stream_buffer: int = Field(default=10_000, ge=100, title="Recent stream entries kept in memory")
    event_end_after_s: float = Field(default=10.0, gt=0, le=3600, title="An object event ends after this long unseen")
    event_update_interval_s: float = Field(
        default=1.0, ge=0, le=600, title="Object event updates are published at most once per ... (s)"
    )
    event_trajectory_interval_s: float = Field(default=1.0, gt=0, title="Event trajectories keep one point per ...")
    event_trajectory_max: int = Field(default=600, ge=2, le=2000, title="Most points an event trajectory keeps")
    snapshot_frames: int = Field(
        default=64, ge=0, le=10_000, title="Frames kept to cut event snapshots from (0: no snapshots, no frames read)"
    )
    event_sweep_s: float = Field(default=0.5, gt=0, le=60, title="How often events unseen are looked for (s)")
    alert_hysteresis_m: float = Field(
        default=3.0, ge=0, le=1000, title="An object enters (leaves) a zone this far inside (outside) its boundary (m)"
    )
    alert_presence_memory_s: float = Field(
        default=60.0, gt=0, le=86_400, title="An object's zones are remembered this long unseen (s)"
    )
    alert_rule_max: int = Field(default=20, ge=1, le=100_000, title="Alerts a rule raises per window at most")
    alert_rule_window_s: float = Field(
        default=60.0, ge=0, le=86_400, title="Window of the per-rule limit; the rest are grouped (0: no limit, s)"
    )
    lifecycle_partitions: int = Field(
        default=0,
        ge=0,
        le=1024,
        title="Partitions of the object lifecycle (by asset), leased among the instances; needed for more than one "
        "instance (0: this instance runs it on the shared subscription)",
    )
    lifecycle_lease_s: float = Field(
        default=10.0, ge=0.3, le=600, title="A partition's lease lasts this long unrenewed (s); then another takes it"
    )

    @field_validator("ingest_origins")
    @classmethod
    def _origins(cls, value: list[str]) -> list[str]:
        return [http_origin(v) for v in value]

    @field_validator("retention_s")
    @classmethod
    def _known_collections(cls, value: dict[str, int]) -> dict[str, int]:
        unknown = sorted(set(value) - set(DEFAULT_RETENTION_S))
        if unknown:
            raise ValueError(f"no retention for unknown collections {unknown}; known: {sorted(DEFAULT_RETENTION_S)}")
        if any(v < 0 for v in value.values()):
            raise ValueError("retention must be >= 0 seconds")
        return {**DEFAULT_RETENTION_S, **value}

    def production_problems(self) -> list[str]:
        """A WHEP upstream token that is set but weak (unset: ingest's WHEP endpoints are open to the back end)."""
        if self.whep_upstream_token is None:
            return []
        reason = secret_weakness(self.whep_upstream_token.get_secret_value())
        variable = env_name(type(self), "whep_upstream_token")
        return [f"{variable} (or {variable}{FILE_SUFFIX}): refused because {reason}"] if reason else []

    @model_validator(mode="after")
    def _production(self) -> BackendSettings:
        if self.mode != "production":
            return self
        if self.server != "waitress":
            raise ValueError("production mode needs server=waitress")
        password = self.admin_password.get_secret_value() if self.admin_password else ""
        reason = weakness(self.admin_username, password, self.min_password_length)
        if reason:
            raise ValueError(f"INUS_BACKEND_ADMIN_PASSWORD refused in production: {reason}")
        problem = uri_credentials_problem(self.mongo_uri)
        if problem:
            raise ValueError(f"MONGO_URI (or MONGO_URI_FILE) refused in production: {problem}")
        return self
