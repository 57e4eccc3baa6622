"""Typed configuration of the local stack (env prefix ``INUS_STACK_``, or a YAML/JSON file)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import yaml
from pydantic import AliasChoices, BaseModel, ConfigDict, Field, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.stack.platform import load_platform
from shared.settings.endpoints import check_tak_url

DEFAULT_SERVICES = ("ingest", "detection", "tracking", "localization", "usv_fusion", "backend")
SIMULATED_ASSETS = {
    "sim-uav1": ["-m", "services.sim", "world", "--asset", "uav1"],
    "sim-mast1": ["-m", "services.sim", "world", "--asset", "mast1"],
    "sim-harbour": ["-m", "services.sim", "harbour"],
}


class ChildConfig(BaseModel):
    """One supervised child: a service module (``python -m services.<name>``) or an explicit command."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(pattern=r"^[A-Za-z0-9_-]{1,64}$", title="Name shown in the log prefix")
    module: str | None = Field(default=None, title="Python module run with -m (default services.<name>)")
    command: list[str] | None = Field(default=None, min_length=1, title="Explicit command line instead")
    env: dict[str, str] = Field(default_factory=dict, title="Extra environment variables")
    enabled: bool = Field(default=True, title="Start this child")
    restart: bool = Field(default=True, title="Restart it when it exits")
    oneshot: bool = Field(
        default=False, title="Run it to completion before the next children start (a failure stops the stack)"
    )
    availability: str | None = Field(
        default=None, title="Service name whose retained availability must say online (default: name)"
    )

    @model_validator(mode="after")
    def _one_way(self) -> ChildConfig:
        if self.module is not None and self.command is not None:
            raise ValueError(f"child {self.name}: give module or command, not both")
        return self


RUN_DIR = "{run_dir}"
"""Replaced in child commands and environment values by the stack's run folder."""

_SIM_FILES = f"{RUN_DIR}/sim"
REPO_DIR = "{repo}"
"""Replaced in the platform description's stack values by the repository root (the stack's working folder)."""
TAK_URL = "{tak_url}"
"""Replaced in the Cursor-on-Target bridge's stack values by the configured TAK endpoint."""
WHEP_PORT = "{ingest_whep_port}"
"""Replaced by ingest's WHEP port: ``INUS_INGEST_WHEP_PORT`` as the environment sets it, else the described one."""
_REPO_ROOT = Path(__file__).resolve().parents[2]


def described_env(name: str) -> dict[str, str]:
    """What the platform description (services/stack/platform.yaml) gives child ``name`` in the local stack."""
    platform = load_platform()
    port = os.environ.get("INUS_INGEST_WHEP_PORT") or str(platform.services["ingest"].ports["whep"].port)
    env = platform.env(name, "stack")
    return {key: value.replace(REPO_DIR, str(_REPO_ROOT)).replace(WHEP_PORT, port) for key, value in env.items()}


def default_children() -> list[ChildConfig]:
    """The simulated world's ground and calibrations, every service, then the simulated assets of the demo."""
    prepare = ChildConfig(
        name="sim-prepare",
        command=[sys.executable, "-m", "services.sim", "prepare", "--out", _SIM_FILES],
        oneshot=True,
        restart=False,
    )
    services = [ChildConfig(name=name, env=described_env(name)) for name in DEFAULT_SERVICES]
    assets = [
        ChildConfig(name=name, command=[sys.executable, *argv], env=described_env(name))
        for name, argv in SIMULATED_ASSETS.items()
    ]
    return [prepare, *services, *assets]


EVENTS_CHILD = "events"


def events_child(tak_url: str) -> ChildConfig:
    """The Cursor-on-Target bridge (``python -m services.events``), sending to ``tak_url``."""
    env = {key: value.replace(TAK_URL, tak_url) for key, value in described_env(EVENTS_CHILD).items()}
    return ChildConfig(name=EVENTS_CHILD, env=env)


class StackSettings(BaseSettings):
    """What the stack starts and how it supervises it."""

    model_config = SettingsConfigDict(env_prefix="INUS_STACK_", extra="forbid", populate_by_name=True)

    children: list[ChildConfig] = Field(
        default_factory=default_children,
        title="Supervised children, started in this order",
    )
    mqtt_url: str | None = Field(
        default=None, validation_alias="MQTT_URL", title="Use this broker instead of starting one"
    )
    mongo_uri: str | None = Field(
        default=None, validation_alias="MONGO_URI", title="Use this MongoDB instead of starting nx-27017"
    )
    mosquitto: str = Field(
        default="mosquitto",
        min_length=1,
        title="Mosquitto binary the stack runs unless MQTT_URL is set (a name on PATH or in sbin, or a path)",
    )
    mqtt_port: int = Field(default=1883, ge=0, le=65535, title="Embedded broker port (0 or taken: a free one)")
    mqtt_consumer_port: int = Field(
        default=1884,
        ge=0,
        le=65535,
        title="Embedded broker's listener for external consumers' accounts (0 or taken: a free one)",
    )
    mongo_port: int = Field(default=27017, ge=0, le=65535, title="nx-27017 port (0 or taken: a free one)")
    free_udp_ports: bool = Field(
        default=False,
        title="Put ingest's UDP ports (the simulated assets' video and MAVLink) on free ones, not only when taken",
    )
    run_dir: Path | None = Field(default=None, title="Where broker config and database live (default: temp)")
    color: bool | None = Field(default=None, title="Coloured log prefixes (default: when stdout is a TTY)")
    startup_timeout_s: float = Field(default=20.0, gt=0, title="Longest wait for the broker and database")
    grace_s: float = Field(default=5.0, gt=0, title="Wait after SIGTERM before SIGKILL at shutdown")
    backoff_initial_s: float = Field(default=0.5, gt=0, title="First restart delay after a crash")
    backoff_max_s: float = Field(default=10.0, gt=0, title="Longest restart delay")
    stable_after_s: float = Field(default=30.0, gt=0, title="Uptime after which the restart delay resets")
    health_interval_s: float = Field(default=2.0, gt=0, title="How often health is evaluated")
    availability_grace_s: float = Field(
        default=30.0, gt=0, title="How long a child may run before it must report online"
    )
    tak_url: str | None = Field(
        default=None,
        validation_alias=AliasChoices("INUS_STACK_TAK_URL", "INUS_EVENTS_TAK_URL"),
        title="Also run the Cursor-on-Target bridge (child events), sending to this TAK endpoint",
    )

    @field_validator("tak_url", mode="before")
    @classmethod
    def _tak_url(cls, value: Any) -> Any:
        if isinstance(value, str):
            return check_tak_url(value) if value else None
        return value

    @model_validator(mode="after")
    def _check(self) -> StackSettings:
        names = [c.name for c in self.children]
        if len(names) != len(set(names)):
            raise ValueError(f"child names must be unique: {names}")
        if self.backoff_max_s < self.backoff_initial_s:
            raise ValueError("backoff_max_s must be >= backoff_initial_s")
        if self.tak_url is not None and EVENTS_CHILD not in names:
            self.children.append(events_child(self.tak_url))
        return self


def load_settings(path: Path | None = None, **overrides: Any) -> StackSettings:
    """Settings from the environment, then a YAML/JSON file (its keys win), then ``overrides``."""
    data: dict[str, Any] = {}
    if path is not None:
        loaded = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        if not isinstance(loaded, dict):
            raise ValueError(f"{path}: the stack config must be a mapping")
        data.update(loaded)
    data.update(overrides)
    return StackSettings(**data)
