"""Typed bus configuration, read from the environment (``MQTT_URL`` and ``INUS_MQTT_*``, or their ``*_FILE``)."""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar
from urllib.parse import unquote, urlparse

from pydantic import Field, SecretStr, model_validator
from pydantic_settings import SettingsConfigDict

from shared.settings import FILE_SUFFIX, PlatformSettings, env_name, weakness


class BusSettings(PlatformSettings):
    """How to reach the broker and how the bus behaves.

    In production mode (``INUS_MODE=production``) an anonymous connection, an empty, short or default
    password, or a CA file that is not there is refused, naming the variable.
    """

    model_config = SettingsConfigDict(env_prefix="INUS_MQTT_", extra="forbid", populate_by_name=True)
    secret_fields: ClassVar[frozenset[str]] = frozenset({"url", "password"})

    url: str = Field(
        default="mqtt://127.0.0.1:1883",
        title="Broker URL: mqtt://[user:password@]host:port, or mqtts:// for TLS",
        validation_alias="MQTT_URL",
    )
    username: str | None = Field(default=None, title="User name (overrides the URL's)")
    password: SecretStr | None = Field(default=None, title="Password (overrides the URL's)")
    ca_file: str | None = Field(default=None, title="CA certificate for TLS")
    keepalive_s: int = Field(default=30, ge=5, le=3600, title="MQTT keepalive (s)")
    session_expiry_s: int = Field(
        default=120,
        ge=0,
        title="Persistent session lifetime for consumers (s); an offline member of a share group keeps its share "
        "of messages this long",
    )
    reconnect_min_s: int = Field(default=1, ge=1, title="First reconnect delay (s)")
    reconnect_max_s: int = Field(default=30, ge=1, title="Longest reconnect delay (s)")
    receive_maximum: int = Field(default=200, ge=1, le=65535, title="QoS 1 messages in flight to us at once")
    ack_batch: int = Field(
        default=32,
        ge=1,
        le=65535,
        title="Most queued QoS 1 messages the worker takes at a time; their acknowledgements leave in one write "
        "once all were handled",
    )
    max_payload_bytes: int = Field(default=8 * 1024 * 1024, ge=1024, title="Largest payload accepted or sent")
    tcp_nodelay: bool = Field(
        default=True,
        title="Send each packet at once (lower latency for sparse messages, lower throughput for bursts)",
    )
    frame_buffer: int = Field(default=4, ge=1, le=1000, title="QoS 0 messages buffered per subscription")
    status_interval_s: float = Field(
        default=5.0, gt=0, le=3600, title="Period of a service's status message (counters, dropped as stale, lag) (s)"
    )
    unrouted_retry_s: float = Field(
        default=30.0,
        ge=0,
        le=3600,
        title="For this long after each connect, a QoS 1 message the broker routed to no subscriber is sent again "
        "(share groups coming back after a broker restart); 0: never",
    )

    @model_validator(mode="after")
    def _check_url(self) -> BusSettings:
        parsed = urlparse(self.url)
        if parsed.scheme not in ("mqtt", "mqtts") or not parsed.hostname:
            raise ValueError(f"MQTT_URL must look like mqtt://host:port, got {_redacted(self.url)!r}")
        if self.reconnect_max_s < self.reconnect_min_s:
            raise ValueError("reconnect_max_s must be >= reconnect_min_s")
        return self

    @property
    def host(self) -> str:
        """Broker host name."""
        return urlparse(self.url).hostname or "127.0.0.1"

    @property
    def port(self) -> int:
        """Broker port (1883, or 8883 for TLS, when the URL gives none)."""
        parsed = urlparse(self.url)
        return parsed.port or (8883 if parsed.scheme == "mqtts" else 1883)

    @property
    def tls(self) -> bool:
        """Whether to connect with TLS."""
        return urlparse(self.url).scheme == "mqtts"

    def credentials(self) -> tuple[str | None, str | None]:
        """User name and password, from the fields or else from the URL."""
        parsed = urlparse(self.url)
        user = self.username or (unquote(parsed.username) if parsed.username else None)
        if self.password is not None:
            password: str | None = self.password.get_secret_value()
        else:
            password = unquote(parsed.password) if parsed.password else None
        return user, password

    def production_problems(self) -> list[str]:
        """An anonymous or weak broker login, or a missing CA file, each naming its variable."""
        cls = type(self)
        user, password = self.credentials()
        user_var, password_var = env_name(cls, "username"), env_name(cls, "password")
        problems: list[str] = []
        if not user:
            problems.append(
                f"{user_var} (or a user in {env_name(cls, 'url')}): empty; production never connects anonymously"
            )
        if self.password is None and password:
            source = f"the password in {env_name(cls, 'url')}"
        else:
            source = f"{password_var} (or {password_var}{FILE_SUFFIX})"
        reason = weakness(password or "", username=user)
        if reason:
            problems.append(f"{source}: refused because {reason}")
        if self.ca_file is not None and not Path(self.ca_file).is_file():
            problems.append(f"{env_name(cls, 'ca_file')}: {self.ca_file} is not a file")
        return problems


def _redacted(url: str) -> str:
    """``url`` with anything before an ``@`` (a user name and password) hidden."""
    head, at, tail = url.rpartition("@")
    if not at:
        return url
    scheme, sep, _ = head.partition("://")
    return f"{scheme}{sep}***@{tail}" if sep else f"***@{tail}"
