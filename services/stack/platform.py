"""The one description of the platform's services (``platform.yaml``): accounts, ports, origins and settings."""

from __future__ import annotations

import functools
import re
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, model_validator

DESCRIPTION = Path(__file__).with_name("platform.yaml")
Target = Literal["stack", "compose", "k8s"]
TARGETS: tuple[Target, ...] = ("stack", "compose", "k8s")
CONTAINERS: tuple[Target, ...] = ("compose", "k8s")
SECRET_REF = re.compile(r"\{secret\.([a-z0-9_-]+)\}")


def account_variable(user: str) -> str:
    """The variable holding broker user ``user``'s password (.env in Compose, the stack's environment)."""
    return f"INUS_BROKER_PASSWORD_{user.upper().replace('-', '_')}"


def secret_ref(name: str) -> str:
    """How a secret's value is written inside a setting's value."""
    return f"{{secret.{name}}}"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Secret(_Strict):
    """One secret value: one variable of .env (Compose) and key of Secret inus-env (Kubernetes)."""

    variable: str = Field(pattern=r"^[A-Z][A-Z0-9_]*$", title="Variable in .env and key in Secret inus-env")
    stack: Literal["generated", "unset"] = Field(default="unset", title="The local stack makes one per run, or none")
    title: str = Field(title="What it protects")


class Port(_Strict):
    """A port a service or server listens on, and where each deployment publishes it."""

    port: int = Field(ge=1, le=65535, title="Container port")
    protocol: Literal["TCP", "UDP"] = Field(default="TCP", title="Transport")
    publish: dict[Target, Literal["all", "loopback"]] = Field(
        default_factory=dict, title="Published beyond the deployment's own network (all interfaces or loopback)"
    )
    origin: bool = Field(default=False, title="The officer's one origin (the workstation, API and video)")
    site: bool = Field(default=False, title="Opened only where a site's asset file listens on it")
    title: str = Field(title="What it carries")


class Setting(_Strict):
    """One environment variable of a service and its value per deployment."""

    secret: str | None = Field(default=None, title="The value is this secret's")
    value: str | None = Field(default=None, title="Literal value in Compose and Kubernetes")
    stack: str | None = Field(default=None, title="Value in the local stack")
    compose: str | None = Field(default=None, title="Value in Compose")
    k8s: str | None = Field(default=None, title="Value in Kubernetes")
    in_: tuple[Target, ...] | None = Field(default=None, alias="in", title="Deployments that set a secret setting")
    why: str | None = Field(default=None, title="Why a deployment where the service runs lacks it")

    @model_validator(mode="after")
    def _one_source(self) -> Setting:
        literal = any(v is not None for v in (self.value, self.stack, self.compose, self.k8s))
        if (self.secret is None) == (not literal) or (self.secret is not None and literal):
            raise ValueError("a setting is either a secret or literal values")
        if self.in_ is not None and self.secret is None:
            raise ValueError("'in' restricts a secret setting; give literals per deployment instead")
        return self

    def values(self, secrets: dict[str, Secret]) -> dict[Target, str]:
        """The value per deployment that sets it (secrets written as ``{secret.NAME}``)."""
        if self.secret is not None:
            targets = self.in_ or (*CONTAINERS, *(("stack",) if secrets[self.secret].stack == "generated" else ()))
            return {t: secret_ref(self.secret) for t in TARGETS if t in targets}
        found: dict[Target, str] = {t: self.value for t in CONTAINERS if self.value is not None}
        for target in TARGETS:
            own = getattr(self, target)
            if own is not None:
                found[target] = own
        return found


class Server(_Strict):
    """The broker or the database: what each deployment names it and its ports."""

    names: dict[Target, str] = Field(title="Service name per deployment (the stack starts its own)")
    ports: dict[str, Port] = Field(title="Ports by name")


class Service(_Strict):
    """One Python service: its broker account, workloads, network, ports and settings."""

    account: str = Field(title="Broker user name")
    module: str | None = Field(default=None, title="python -m module (default services.<name>)")
    in_: tuple[Target, ...] = Field(default=TARGETS, alias="in", title="Deployments that run it")
    optional: dict[Target, str] = Field(default_factory=dict, title="Deployments that start it only when asked")
    workloads: dict[Target, list[str]] = Field(default_factory=dict, title="Names per deployment (default: its name)")
    network: dict[Target, Literal["host"]] = Field(default_factory=dict, title="Host networking per deployment")
    ports: dict[str, Port] = Field(default_factory=dict, title="Ports by name")
    settings: dict[str, Setting] = Field(default_factory=dict, title="Environment variables the service needs")


class Platform(_Strict):
    """The whole description."""

    version: Literal[1] = Field(title="Format version")
    secrets: dict[str, Secret] = Field(title="Secrets by name")
    accounts: dict[Literal["asset", "service", "backend", "readonly", "bridge"], list[str]] = Field(
        title="Broker users per role"
    )
    broker: dict[Literal["compose", "compose_host", "k8s"], str] = Field(title="MQTT_URL per deployment")
    compose_gateway: str = Field(title="Host side of the Compose network, where host-networked services listen")
    servers: dict[str, Server] = Field(title="Broker and database")
    services: dict[str, Service] = Field(title="The Python services by name")

    @model_validator(mode="after")
    def _references(self) -> Platform:
        users = {user for names in self.accounts.values() for user in names}
        for name, service in self.services.items():
            if service.account not in users:
                raise ValueError(f"service {name}: account {service.account} is in no role")
            for key, setting in service.settings.items():
                if setting.secret is not None and setting.secret not in self.secrets:
                    raise ValueError(f"{name} {key}: unknown secret {setting.secret}")
                values = setting.values(self.secrets)
                unknown = {ref for text in values.values() for ref in SECRET_REF.findall(text)} - set(self.secrets)
                if unknown:
                    raise ValueError(f"{name} {key}: unknown secrets {sorted(unknown)}")
                lacking = [t for t in service.in_ if t not in values]
                if lacking and not setting.why:
                    raise ValueError(f"{name} {key}: not set in {lacking}; say why")
        return self

    def account_secret(self, user: str) -> str:
        """The secret holding a broker user's password."""
        return f"broker-{user}"

    def secret_variables(self) -> dict[str, str]:
        """Variable -> secret name, for every secret and every account's password."""
        found = {secret.variable: name for name, secret in self.secrets.items()}
        for names in self.accounts.values():
            for user in names:
                found[account_variable(user)] = self.account_secret(user)
        return found

    def generated_secrets(self) -> list[str]:
        """Secrets the local stack makes once per run."""
        return [name for name, secret in self.secrets.items() if secret.stack == "generated"]

    def env(self, name: str, target: Target) -> dict[str, str]:
        """The environment ``target`` must give service ``name`` (values with ``{secret.NAME}`` references)."""
        service = self.services[name]
        if target not in service.in_:
            return {}
        env: dict[str, str] = {}
        if target != "stack":
            host = service.network.get(target) == "host"
            env["MQTT_URL"] = self.broker["compose_host" if host and target == "compose" else target]
            env["INUS_MODE"] = "production"
            env["INUS_MQTT_USERNAME"] = service.account
            env["INUS_MQTT_PASSWORD"] = secret_ref(self.account_secret(service.account))
        for key, setting in service.settings.items():
            value = setting.values(self.secrets).get(target)
            if value is not None:
                env[key] = value
        return env


@functools.cache
def load_platform(path: Path = DESCRIPTION) -> Platform:
    """The description in ``path`` (default: the one beside this module)."""
    return Platform.model_validate(yaml.safe_load(path.read_text(encoding="utf-8")))
