"""Static checks of docker-compose.yml and deploy/docker/ (no Docker engine runs here)."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

from broker.accounts import AccountSettings
from services.events.config import EventsSettings

ROOT = Path(__file__).resolve().parents[3]
COMPOSE = ROOT / "docker-compose.yml"
ENV_EXAMPLE = ROOT / ".env.example"
PYTHON_SERVICES = ("ingest", "detection", "tracking", "localization", "usv_fusion", "backend")
SIM_SERVICES = ("sim-uav1", "sim-mast1", "sim-harbour")
TAK_SERVICES = ("events",)
_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?:(:?[-?+])([^}]*))?\}")


def _compose() -> dict[str, Any]:
    data = yaml.safe_load(COMPOSE.read_text(encoding="utf-8"))
    assert isinstance(data, dict)
    return data


def _services() -> dict[str, dict[str, Any]]:
    services = _compose()["services"]
    assert isinstance(services, dict)
    return services


def _env_example() -> dict[str, str]:
    values: dict[str, str] = {}
    for line in ENV_EXAMPLE.read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            key, sep, value = line.partition("=")
            assert sep, f".env.example line without '=': {line!r}"
            values[key.strip()] = value.strip()
    return values


def _interpolate(text: str, env: dict[str, str]) -> str:
    """Resolve ${VAR}, ${VAR:-default} and ${VAR:?error} the way compose does (defaults for empty values)."""

    def one(match: re.Match[str]) -> str:
        name, op, arg = match.group(1), match.group(2), match.group(3) or ""
        value = env.get(name, "")
        if op in (":-", "-") and not value:
            return arg
        return value

    return _VAR.sub(one, text)


def _dockerfile(service: dict[str, Any]) -> Path:
    build = service["build"]
    return (ROOT / build["context"] / build["dockerfile"]).resolve()


def _has_healthcheck(service: dict[str, Any]) -> bool:
    check = service.get("healthcheck")
    if check is not None:
        return not check.get("disable", False) and check.get("test") not in (None, ["NONE"])
    if "build" not in service:
        return False
    text = _dockerfile(service).read_text(encoding="utf-8")
    return bool(re.search(r"^HEALTHCHECK\s+(--\S+\s+)*(\\\s*)?CMD", text, re.MULTILINE))


def _module_runs(module: str) -> bool:
    spec = importlib.util.find_spec(module)
    if spec is not None and spec.submodule_search_locations is not None:
        spec = importlib.util.find_spec(f"{module}.__main__")
    return spec is not None


def test_official_images_for_database_and_broker() -> None:
    services = _services()
    assert services["mongo"]["image"] == "mongo:7"
    assert services["mosquitto"]["image"] == "eclipse-mosquitto:2"
    mounts = services["mosquitto"]["volumes"]
    assert "./broker/mosquitto.conf:/mosquitto/config/mosquitto.conf:ro" in mounts
    assert (ROOT / "broker" / "mosquitto.conf").is_file()


def test_every_python_service_is_built_from_its_own_dockerfile() -> None:
    services = _services()
    for name in PYTHON_SERVICES:
        service = services[name]
        assert (ROOT / service["build"]["context"]).is_dir(), name
        dockerfile = _dockerfile(service)
        assert dockerfile.is_file(), dockerfile
        assert dockerfile.parent == ROOT / "deploy" / "docker"
        assert dockerfile.name == f"{name}.Dockerfile"
        assert service["command"] == ["python", "-m", f"services.{name}"]


@pytest.mark.parametrize("dockerfile", sorted((ROOT / "deploy" / "docker").glob("*.Dockerfile")), ids=lambda p: p.name)
def test_dockerfiles_are_slim_non_root_and_copy_what_exists(dockerfile: Path) -> None:
    text = dockerfile.read_text(encoding="utf-8")
    bases = re.findall(r"^FROM\s+(\S+)", text, re.MULTILINE)
    assert bases and all(base == "python:3.11-slim" for base in bases), bases
    users = re.findall(r"^USER\s+(\S+)", text, re.MULTILINE)
    assert users and users[-1] not in ("root", "0", "0:0"), "the final stage must run as a non-root user"
    for sources in re.findall(r"^COPY\s+(?!--from)(?:--\S+\s+)*(.+)$", text, re.MULTILINE):
        for source in sources.split()[:-1]:
            assert (ROOT / source).exists(), f"{dockerfile.name} copies missing {source}"
    health = re.search(r"^HEALTHCHECK(?:.*\\\n)*.*", text, re.MULTILINE)
    assert health is not None, "every image declares its health check"
    modules = re.findall(r'"python", "-m", "([\w.]+)"', health.group(0))
    assert modules or health.group(0) == "HEALTHCHECK NONE", health.group(0)
    for module in modules:
        assert _module_runs(module), f"{dockerfile.name}: health check runs missing {module}"
    ignore = dockerfile.with_name(dockerfile.name + ".dockerignore")
    assert ignore.is_file(), "each Dockerfile keeps its build context small with <Dockerfile>.dockerignore"
    assert ignore.read_text(encoding="utf-8").splitlines()[1] == "*"


def test_every_command_module_exists_in_the_tree() -> None:
    missing = []
    for name, service in _services().items():
        command = service.get("command")
        if isinstance(command, list) and command[:2] == ["python", "-m"] and not _module_runs(command[2]):
            missing.append(f"{name}: python -m {command[2]}")
    assert missing == [], "compose runs modules that cannot start: " + "; ".join(missing)


def test_every_variable_is_documented_in_env_example() -> None:
    documented = _env_example()
    used = set(_VAR.findall(COMPOSE.read_text(encoding="utf-8")))
    undocumented = sorted({name for name, _op, _arg in used} - set(documented))
    assert undocumented == []
    assert "INUS_MONGO_PASSWORD" in documented


def test_secrets_are_required_and_empty_in_the_example() -> None:
    documented = _env_example()
    text = COMPOSE.read_text(encoding="utf-8")
    for name, op, _arg in _VAR.findall(text):
        if "PASSWORD" in name:
            assert op == ":?", f"{name} must fail loudly when unset"
            assert documented[name] == "", f".env.example must not ship a value for {name}"


def test_each_service_logs_in_as_an_account_of_the_broker() -> None:
    documented = _env_example()
    settings = AccountSettings(
        service_users=documented["INUS_BROKER_SERVICE_USERS"],
        backend_users=documented["INUS_BROKER_BACKEND_USERS"],
        asset_users=documented["INUS_BROKER_ASSET_USERS"],
        readonly_users=documented["INUS_BROKER_READONLY_USERS"],
        bridge_users=documented["INUS_BROKER_BRIDGE_USERS"],
    )
    accounts = {name for names in settings.by_role().values() for name in names}
    for name in (*PYTHON_SERVICES, *TAK_SERVICES):
        env = _services()[name]["environment"]
        user = env["INUS_MQTT_USERNAME"]
        assert user in accounts, f"{name} logs in as {user}, which .env.example does not create"
        assert f"INUS_BROKER_PASSWORD_{user.upper()}" in env["INUS_MQTT_PASSWORD"]
        host_network = _services()[name].get("network_mode") == "host"
        broker = "mqtt://127.0.0.1:${INUS_MQTT_PORT:-1883}" if host_network else "mqtt://mosquitto:1883"
        assert env["MQTT_URL"] == broker, f"{name}: the broker's name, or its loopback port from the host network"


def test_host_ports_do_not_clash() -> None:
    env = _env_example()
    published: dict[str, str] = {}
    for name, service in _services().items():
        for entry in service.get("ports", []):
            spec = _interpolate(str(entry), env)
            host = spec.rsplit(":", 1)[0].split(":")[-1]
            assert host.isdigit(), f"{name}: unresolved port {entry!r}"
            assert host not in published, f"{name} and {published.get(host)} both publish {host}"
            published[host] = name
    assert {"1883", "8883", "8080"} <= set(published)


def test_health_checks_and_start_order() -> None:
    services = _services()
    for name, service in services.items():
        if name == "broker-init":
            assert service["restart"] == "no"
            continue
        assert _has_healthcheck(service), f"{name} has no health check"
        for dependency, rule in service.get("depends_on", {}).items():
            wanted = "service_completed_successfully" if dependency == "broker-init" else "service_healthy"
            assert rule["condition"] == wanted, f"{name} -> {dependency}"
            assert dependency in services
    assert "mongo" in services["backend"]["depends_on"]
    assert services["mosquitto"]["depends_on"]["broker-init"]["condition"] == "service_completed_successfully"


def test_sim_is_a_profile_and_the_core_is_not() -> None:
    services = _services()
    for name in SIM_SERVICES:
        assert services[name]["profiles"] == ["sim"]
        assert services[name]["command"][:4] == [
            "python",
            "-m",
            "services.sim",
            "world" if "harbour" not in name else "harbour",
        ]
        assert _dockerfile(services[name]).name == "sim.Dockerfile"
        # a streaming asset's status is ingest's: its container is healthy when the simulator itself is online
        probe = ["sim-world", "--instance"] if "harbour" not in name else ["--asset"]
        assert services[name]["healthcheck"]["test"][: 4 + len(probe)] == [
            "CMD",
            "python",
            "-m",
            "services.stack.probe",
            *probe,
        ]
    assert all("profiles" not in services[name] for name in PYTHON_SERVICES)


def test_the_cot_bridge_is_the_tak_profile_with_its_own_image_and_bridge_account() -> None:
    service = _services()["events"]
    assert service["profiles"] == ["tak"]
    assert service["command"] == ["python", "-m", "services.events"]
    assert _dockerfile(service).name == "events.Dockerfile"
    env = service["environment"]
    bridges = AccountSettings(bridge_users=_env_example()["INUS_BROKER_BRIDGE_USERS"]).bridge_users
    assert env["INUS_MQTT_USERNAME"] in bridges
    resolved = {key: _interpolate(str(value), {}) for key, value in env.items() if key.startswith("INUS_EVENTS_")}
    assert resolved == {"INUS_EVENTS_TAK_URL": "udp://239.2.3.1:6969", "INUS_EVENTS_VIDEO_BASE_URL": ""}
    settings = EventsSettings.model_validate({k.removeprefix("INUS_EVENTS_").lower(): v for k, v in resolved.items()})
    assert settings.video_base_url is None, "an empty .env value means each camera's own WHEP URL"


def test_volumes_persist_database_and_broker() -> None:
    compose = _compose()
    assert {"mongo-data", "broker-data", "broker-secrets"} <= set(compose["volumes"])
    assert "mongo-data:/data/db" in compose["services"]["mongo"]["volumes"]
    assert "broker-data:/mosquitto/data" in compose["services"]["mosquitto"]["volumes"]


def test_broker_init_prepares_the_files_the_broker_config_names() -> None:
    service = _services()["broker-init"]
    assert service["env_file"] == ".env"
    assert service["command"][:3] == ["python", "-m", "broker.prepare"]
    assert _module_runs("broker.prepare")
    conf = (ROOT / "broker" / "mosquitto.conf").read_text(encoding="utf-8")
    for path in ("/mosquitto/secrets/passwd", "/mosquitto/secrets/acl", "/mosquitto/secrets/tls/server.crt"):
        assert path in conf
    assert "broker-secrets:/mosquitto/secrets:ro" in _services()["mosquitto"]["volumes"]
