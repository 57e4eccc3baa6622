"""Typed bus configuration, read from the environment (``MQTT_URL`` and ``INUS_MQTT_*``)."""

from __future__ import annotations

from urllib.parse import unquote, urlparse

from pydantic import Field, SecretStr, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class BusSettings(BaseSettings):
    """How to reach the broker and how the bus behaves."""

    model_config = SettingsConfigDict(env_prefix="INUS_MQTT_", extra="forbid", populate_by_name=True)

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
    max_payload_bytes: int = Field(default=8 * 1024 * 1024, ge=1024, title="Largest payload accepted or sent")
    tcp_nodelay: bool = Field(
        default=True,
        title="Send each packet at once (lower latency for sparse messages, lower throughput for bursts)",
    )
    frame_buffer: int = Field(default=4, ge=1, le=1000, title="QoS 0 messages buffered per subscription")

    @model_validator(mode="after")
    def _check_url(self) -> BusSettings:
        parsed = urlparse(self.url)
        if parsed.scheme not in ("mqtt", "mqtts") or not parsed.hostname:
            raise ValueError(f"MQTT_URL must look like mqtt://host:port, got {self.url!r}")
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
