"""docker-compose.yml brought up through the ``docker`` SDK where a Docker engine answers: health and the login.

The fixture reads docker-compose.yml as Compose does (interpolation from a generated ``.env``, start order by
``depends_on`` conditions, health checks) and creates the networks, volumes, images and containers with the
Docker Engine API; it starts the default services (no profile). Without the SDK or an engine it skips, saying
which is missing.
"""

from __future__ import annotations

import io
import json
import re
import secrets
import socket
import tarfile
import time
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = ROOT / "docker-compose.yml"
ENV_EXAMPLE = ROOT / ".env.example"
HEALTHY_TIMEOUT_S = 240
_VAR = re.compile(r"\$\$|\$\{([A-Za-z_][A-Za-z0-9_]*)(?:(:?[-?+])([^}]*))?\}")
_DURATION = re.compile(r"^(\d+)(ms|s|m)$")

pytestmark = pytest.mark.slow


def _engine() -> Any:
    """A client of an answering Docker engine, or a skip saying what is missing."""
    docker = pytest.importorskip("docker", reason="the docker SDK (the dev extra: pip install -e '.[dev]') is missing")
    try:
        client = docker.from_env()
        client.ping()
    except docker.errors.DockerException as exc:
        pytest.skip(f"no Docker engine answers (DOCKER_HOST or /var/run/docker.sock): {exc}")
    return client


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def dot_env() -> dict[str, str]:
    """.env as an operator fills it in: .env.example with every empty value given a strong one, free host ports."""
    env: dict[str, str] = {}
    for line in ENV_EXAMPLE.read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            key, _, value = line.partition("=")
            env[key.strip()] = value.strip()
    for key, value in env.items():
        if not value and key != "INUS_BROKER_ASSET_USERS" and not key.startswith("INUS_EVENTS_"):
            env[key] = secrets.token_urlsafe(24)
    env["INUS_MONGO_USER"] = "inus"
    env.update(INUS_HTTP_PORT=str(_free_port()), INUS_MQTT_PORT=str(_free_port()), INUS_MQTTS_PORT=str(_free_port()))
    return env


def interpolate(value: Any, env: dict[str, str]) -> Any:
    """Compose's interpolation of every string in ``value``: ${VAR}, ${VAR:-default}, ${VAR:?error}, $$."""
    if isinstance(value, dict):
        return {key: interpolate(item, env) for key, item in value.items()}
    if isinstance(value, list):
        return [interpolate(item, env) for item in value]
    if not isinstance(value, str):
        return value

    def one(match: re.Match[str]) -> str:
        if match.group(0) == "$$":
            return "$"
        name, op, arg = match.group(1), match.group(2), match.group(3) or ""
        current = env.get(name, "")
        if op in (":?", "?") and not current:
            raise ValueError(f"{name}: {arg}")
        return arg if op in (":-", "-") and not current else current

    return _VAR.sub(one, value)


def _nanoseconds(text: str) -> int:
    match = _DURATION.match(text)
    assert match, text
    factor = {"ms": 10**6, "s": 10**9, "m": 60 * 10**9}[match.group(2)]
    return int(match.group(1)) * factor


def _context(dockerfile: str) -> io.BytesIO:
    """The build context its ``<Dockerfile>.dockerignore`` allows: the Dockerfile and the ``!`` paths."""
    ignore = (ROOT / f"{dockerfile}.dockerignore").read_text(encoding="utf-8").splitlines()
    allowed = [line[1:].rstrip("/") for line in ignore if line.startswith("!")]
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w") as tar:
        tar.add(ROOT / dockerfile, arcname=dockerfile)
        for path in allowed:
            tar.add(ROOT / path, arcname=path, filter=lambda info: None if "__pycache__" in info.name else info)
    buffer.seek(0)
    return buffer


@dataclass
class ComposeStack:
    """The project's containers, network, volumes and images, removed again by ``down``."""

    client: Any
    project: str
    env: dict[str, str]
    containers: dict[str, Any] = field(default_factory=dict)
    networks: list[Any] = field(default_factory=list)
    volumes: list[Any] = field(default_factory=list)
    images: list[str] = field(default_factory=list)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.env['INUS_HTTP_PORT']}"

    def up(self, compose: dict[str, Any]) -> None:
        """Create what the default services need and start them in dependency order, waiting on conditions."""
        from docker.types import IPAMConfig, IPAMPool

        ipam = compose.get("networks", {}).get("default", {}).get("ipam", {}).get("config", [])
        pools = [IPAMPool(subnet=c["subnet"], gateway=c.get("gateway")) for c in ipam]
        network = self.client.networks.create(
            f"{self.project}_default", driver="bridge", ipam=IPAMConfig(pool_configs=pools) if pools else None
        )
        self.networks.append(network)
        for name in compose.get("volumes", {}):
            self.volumes.append(self.client.volumes.create(f"{self.project}_{name}"))
        services = {name: s for name, s in compose["services"].items() if not s.get("profiles")}
        for name in _start_order(services):
            service = services[name]
            for dependency, rule in service.get("depends_on", {}).items():
                self.wait(dependency, rule["condition"])
            self._start(name, service, network)
        self.wait("backend", "service_healthy")

    def _image(self, name: str, service: dict[str, Any]) -> str:
        if "image" in service:
            self.client.images.pull(service["image"])
            return str(service["image"])
        tag = f"{self.project}-{name}:test"
        dockerfile = service["build"]["dockerfile"]
        context = _context(dockerfile)
        self.client.images.build(fileobj=context, custom_context=True, dockerfile=dockerfile, tag=tag, rm=True)
        self.images.append(tag)
        return tag

    def _start(self, name: str, service: dict[str, Any], network: Any) -> None:
        options: dict[str, Any] = {
            "name": f"{self.project}-{name}",
            "command": service.get("command"),
            "environment": {**(self.env if service.get("env_file") else {}), **service.get("environment", {})},
            "init": bool(service.get("init")),
            "user": service.get("user"),
            "volumes": self._mounts(service.get("volumes", [])),
        }
        ports: dict[str, Any] = {}
        for entry in service.get("ports", []):
            parts = str(entry).split(":")
            ports[f"{parts[-1]}/tcp"] = (parts[0], int(parts[1])) if len(parts) == 3 else int(parts[0])
        if ports:
            options["ports"] = ports
        check = service.get("healthcheck")
        if check:
            options["healthcheck"] = {
                "test": check["test"],
                **{k: _nanoseconds(check[k]) for k in ("interval", "timeout", "start_period") if k in check},
                **({"retries": check["retries"]} if "retries" in check else {}),
            }
        host = service.get("network_mode") == "host"
        if host:
            options["network_mode"] = "host"
        container = self.client.containers.create(self._image(name, service), **options)
        self.containers[name] = container
        if not host:
            network.connect(container, aliases=[name])
        container.start()

    def _mounts(self, entries: list[str]) -> dict[str, dict[str, str]]:
        mounts = {}
        for entry in entries:
            source, target, *mode = entry.split(":")
            bind = source.startswith((".", "/"))
            source = str((ROOT / source).resolve()) if bind else f"{self.project}_{source}"
            mounts[source] = {"bind": target, "mode": mode[0] if mode else "rw"}
        return mounts

    def wait(self, name: str, condition: str) -> None:
        """Until ``name`` meets a Compose ``depends_on`` condition (healthy, or exited 0)."""
        container = self.containers[name]
        deadline = time.monotonic() + HEALTHY_TIMEOUT_S
        while time.monotonic() < deadline:
            container.reload()
            state = container.attrs["State"]
            if condition == "service_completed_successfully" and state["Status"] == "exited":
                assert state["ExitCode"] == 0, container.logs(tail=50).decode(errors="replace")
                return
            if condition == "service_healthy" and state.get("Health", {}).get("Status") == "healthy":
                return
            assert state["Status"] != "exited" or condition == "service_completed_successfully", (
                f"{name} exited: " + container.logs(tail=50).decode(errors="replace")
            )
            time.sleep(2)
        raise AssertionError(f"{name}: not {condition} in {HEALTHY_TIMEOUT_S} s: {container.logs(tail=50)!r}")

    def down(self) -> None:
        """Remove the containers, the network, the volumes and the images this run made."""
        for container in reversed(list(self.containers.values())):
            container.remove(force=True, v=True)
        for network in self.networks:
            network.remove()
        for volume in self.volumes:
            volume.remove(force=True)
        for tag in self.images:
            self.client.images.remove(tag, noprune=False)


def _start_order(services: dict[str, Any]) -> list[str]:
    """Services after the ones they depend on (Compose's order)."""
    order: list[str] = []

    def visit(name: str) -> None:
        if name not in order:
            for dependency in services[name].get("depends_on", {}):
                visit(dependency)
            order.append(name)

    for name in services:
        visit(name)
    return order


@pytest.fixture(scope="module")
def compose_stack() -> Iterator[ComposeStack]:
    """The Compose stack's default services, up and healthy, on free host ports; removed afterwards."""
    client = _engine()
    env = dot_env()
    compose = interpolate(yaml.safe_load(COMPOSE.read_text(encoding="utf-8")), env)
    stack = ComposeStack(client, f"inus-acceptance-{secrets.token_hex(3)}", env)
    try:
        stack.up(compose)
        yield stack
    finally:
        stack.down()


def _request(url: str, body: dict[str, Any] | None = None, token: str | None = None) -> tuple[int, Any]:
    headers = {"Content-Type": "application/json"} | ({"Authorization": f"Bearer {token}"} if token else {})
    data = json.dumps(body).encode() if body is not None else None
    with urllib.request.urlopen(urllib.request.Request(url, data=data, headers=headers), timeout=30) as res:
        return res.status, json.loads(res.read())


def test_interpolation_follows_compose() -> None:
    """The fixture's reading of docker-compose.yml (this part runs without an engine)."""
    env = {"A": "1", "EMPTY": ""}
    assert interpolate("${A}-${EMPTY:-d}-${MISSING-e}-$$SYS", env) == "1-d-e-$SYS"
    with pytest.raises(ValueError, match="EMPTY: say"):
        interpolate("${EMPTY:?say}", env)
    compose = interpolate(yaml.safe_load(COMPOSE.read_text(encoding="utf-8")), dot_env())
    order = _start_order({n: s for n, s in compose["services"].items() if not s.get("profiles")})
    assert order.index("broker-init") < order.index("mosquitto") < order.index("backend")
    assert order.index("mongo") < order.index("backend")


def test_each_image_is_built_from_what_its_dockerignore_allows() -> None:
    with tarfile.open(fileobj=_context("deploy/docker/backend.Dockerfile")) as tar:
        names = tar.getnames()
    wanted = {"deploy", "pyproject.toml", "README.md", "shared", "services", "broker"}
    assert {name.split("/")[0] for name in names} == wanted
    assert "services/backend/app.py" in names and not any("__pycache__" in name for name in names)


def test_the_workstation_answers_health_and_the_admin_logs_in(compose_stack: ComposeStack) -> None:
    status, health = _request(compose_stack.url + "/health")
    assert status == 200, health
    status, login = _request(
        compose_stack.url + "/api/v1/auth/login",
        {"username": "admin", "password": compose_stack.env["INUS_BACKEND_ADMIN_PASSWORD"]},
    )
    assert status == 200 and login["token"]
    status, me = _request(compose_stack.url + "/api/v1/auth/me", token=login["token"])
    assert status == 200 and me["username"] == "admin"


def test_every_default_service_turns_healthy(compose_stack: ComposeStack) -> None:
    """Host-networked ingest on the broker's loopback port and every bridged service report online."""
    for name, container in compose_stack.containers.items():
        if name != "broker-init":
            compose_stack.wait(name, "service_healthy")
        assert container.name.startswith(compose_stack.project)
