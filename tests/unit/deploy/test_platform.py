"""The local stack, docker-compose.yml and deploy/k8s against the one description (services/stack/platform.yaml).

Each deployment is rendered to the environment, ports and accounts it gives every service, secrets written as
``{secret.NAME}``, and compared with the description; ``differences`` lists every mismatch, and the mutation
tests prove that it sees a real one in each deployment.
"""

from __future__ import annotations

import copy
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from pydantic import ValidationError
from pydantic_settings import BaseSettings

from services.backend.config import BackendSettings
from services.detection.config import DetectionSettings
from services.events.config import EventsSettings
from services.ingest.assets import udp_ports
from services.ingest.assets_loader import load_assets
from services.ingest.config import IngestSettings
from services.localization.config import LocalizationSettings
from services.sim.world.asset import WorldAssetSettings
from services.stack.config import REPO_DIR, WHEP_PORT, ChildConfig, StackSettings, events_child
from services.stack.logs import PrefixedPrinter
from services.stack.platform import SECRET_REF, Platform, load_platform, secret_ref
from services.stack.stack import Endpoints, Stack
from services.stack.udp_ports import UdpPorts
from services.tracking.config import TrackingSettings
from services.usv_fusion.config import FusionSettings
from shared.bus.config import BusSettings

ROOT = Path(__file__).resolve().parents[3]
DESCRIPTION = ROOT / "services" / "stack" / "platform.yaml"
COMPOSE = ROOT / "docker-compose.yml"
ENV_EXAMPLE = ROOT / ".env.example"
K8S = ROOT / "deploy" / "k8s"
ENV_SECRET = "inus-env"
ONE_SHOTS = {"sim-prepare"}
"""Stack children that are no service: the simulated world's files, made before the services start."""
COMPOSE_JOBS = {"broker-init"}
"""Compose services that are no Python service of the description: the broker's one-shot secrets job."""
SETTINGS: dict[str, type[BaseSettings]] = {
    "INUS_BACKEND_": BackendSettings,
    "INUS_DETECTION_": DetectionSettings,
    "INUS_LOCALIZATION_": LocalizationSettings,
    "INUS_TRACKING_": TrackingSettings,
    "INUS_INGEST_": IngestSettings,
    "INUS_USV_FUSION_": FusionSettings,
    "INUS_EVENTS_": EventsSettings,
    "INUS_SIM_WORLD_": WorldAssetSettings,
    "INUS_MQTT_": BusSettings,
}
DEFAULT_PORTS: dict[tuple[str, str], tuple[type[BaseSettings], str]] = {
    ("backend", "http"): (BackendSettings, "port"),
    ("ingest", "whep"): (IngestSettings, "whep_port"),
}
"""Ports the stack leaves at the service's default (settings class, field): the described port must be it."""
_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?:(:?[-?+])([^}]*))?\}")
_K8S_VAR = re.compile(r"\$\(([A-Za-z_][A-Za-z0-9_]*)\)")


# --- loading the three deployments ---------------------------------------------------------------------------


def env_example(text: str | None = None) -> dict[str, str]:
    """The variables of .env.example (or of ``text``)."""
    source = ENV_EXAMPLE.read_text(encoding="utf-8") if text is None else text
    values: dict[str, str] = {}
    for line in source.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            key, _, value = line.partition("=")
            values[key.strip()] = value.strip()
    return values


def compose_file() -> dict[str, Any]:
    data = yaml.safe_load(COMPOSE.read_text(encoding="utf-8"))
    assert isinstance(data, dict)
    return data


def k8s_documents() -> list[dict[str, Any]]:
    """Every resource ``kubectl apply -k`` creates, then the secret template."""
    kustomization = yaml.safe_load((K8S / "kustomization.yaml").read_text(encoding="utf-8"))
    names = [*kustomization["resources"], "secrets.template.yaml"]
    return [doc for name in names for doc in yaml.safe_load_all((K8S / name).read_text(encoding="utf-8")) if doc]


def stack_children() -> list[ChildConfig]:
    """What ``python -m services.stack`` starts by default, and its Cursor-on-Target bridge when asked."""
    settings = StackSettings(mqtt_url=None, mongo_uri=None, tak_url=None)
    return [*settings.children, events_child("{tak_url}")]


def description() -> dict[str, Any]:
    data = yaml.safe_load(DESCRIPTION.read_text(encoding="utf-8"))
    assert isinstance(data, dict)
    return data


# --- rendering ------------------------------------------------------------------------------------------------


def _interpolate(text: str, env: dict[str, str], secrets: dict[str, str], problems: list[str], where: str) -> str:
    """Resolve ${VAR}, ${VAR:-default} and ${VAR:?error} as Compose does; a secret must be required (:?)."""

    def one(match: re.Match[str]) -> str:
        name, op, arg = match.group(1), match.group(2), match.group(3) or ""
        if name in secrets:
            if op != ":?":
                problems.append(f"compose {where}: secret {name} must be ${{{name}:?...}} (fail loudly when unset)")
            if env.get(name, "") != "":
                problems.append(f".env.example ships a value for secret {name}")
            return secret_ref(secrets[name])
        value = env.get(name, "")
        return arg if op in (":-", "-") and not value else value

    return _VAR.sub(one, text)


def _published(entry: str, env: dict[str, str]) -> tuple[int, str]:
    """(container port, 'all' or 'loopback') of one Compose port publication."""
    parts = _VAR.sub(lambda m: env.get(m.group(1)) or (m.group(3) or ""), entry).split(":")
    return int(parts[-1].split("/")[0]), "loopback" if parts[0] == "127.0.0.1" and len(parts) == 3 else "all"


def compose_differences(platform: Platform, compose: dict[str, Any], env: dict[str, str]) -> list[str]:
    """How docker-compose.yml differs from the description."""
    problems: list[str] = []
    secrets = platform.secret_variables()
    services: dict[str, Any] = compose["services"]
    server_names = {server.names["compose"]: server for server in platform.servers.values()}
    described = {name for name, s in platform.services.items() if "compose" in s.in_}
    for name in sorted(set(services) - described - set(server_names) - COMPOSE_JOBS):
        problems.append(f"compose runs {name}, which the description lacks")
    for name in sorted(described - set(services)):
        problems.append(f"compose lacks service {name}")
    for name in sorted(described & set(services)):
        service, spec = platform.services[name], services[name]
        where = name
        raw = {key: str(value) for key, value in (spec.get("environment") or {}).items()}
        actual = {key: _interpolate(value, env, secrets, problems, f"{where} {key}") for key, value in raw.items()}
        problems += _env_differences(f"compose {where}", platform.env(name, "compose"), actual)
        module = service.module or f"services.{name}"
        if spec.get("command", [])[:3] != ["python", "-m", module]:
            problems.append(f"compose {where}: runs {spec.get('command')}, not python -m {module}")
        host = spec.get("network_mode") == "host"
        if host != (service.network.get("compose") == "host"):
            problems.append(f"compose {where}: network_mode {spec.get('network_mode')} differs from the description")
        if ("compose" in service.optional) != bool(spec.get("profiles")):
            problems.append(f"compose {where}: profiles {spec.get('profiles')} differ from optional")
        wanted = {(p.port, p.publish["compose"]) for p in service.ports.values() if "compose" in p.publish}
        problems += _port_differences(f"compose {where}", wanted, spec, env)
    for name, server in server_names.items():
        wanted = {(p.port, p.publish["compose"]) for p in server.ports.values() if "compose" in p.publish}
        problems += _port_differences(f"compose {name}", wanted, services.get(name, {}), env)
    ipam = compose.get("networks", {}).get("default", {}).get("ipam", {})
    gateways = [config.get("gateway") for config in ipam.get("config", [])]
    if gateways != [platform.compose_gateway]:
        problems.append(f"compose network gateway {gateways} is not compose_gateway {platform.compose_gateway}")
    return problems


def _port_differences(where: str, wanted: set[tuple[int, Any]], spec: dict[str, Any], env: dict[str, str]) -> list[str]:
    published = {_published(str(entry), env) for entry in spec.get("ports", [])}
    return [f"{where}: publishes {sorted(published)}, the description {sorted(wanted)}"] if published != wanted else []


def _env_differences(where: str, wanted: dict[str, str], actual: dict[str, str]) -> list[str]:
    problems = [f"{where}: lacks {key}={wanted[key]!r}" for key in sorted(set(wanted) - set(actual))]
    problems += [f"{where}: sets {key}, which the description lacks" for key in sorted(set(actual) - set(wanted))]
    problems += [
        f"{where}: {key}={actual[key]!r}, the description says {wanted[key]!r}"
        for key in sorted(set(wanted) & set(actual))
        if wanted[key] != actual[key]
    ]
    return problems


def _k8s_env(container: dict[str, Any], configs: dict[str, dict[str, str]], secrets: dict[str, str]) -> dict[str, str]:
    """A container's environment with ConfigMap values, ``{secret.NAME}``, ``{field:PATH}`` and $(VAR) resolved."""
    env: dict[str, str] = {}
    for item in container.get("env", []):
        source = item.get("valueFrom")
        if source is None:
            value = _K8S_VAR.sub(lambda m: env.get(m.group(1), m.group(0)), str(item.get("value", "")))
        elif "secretKeyRef" in source:
            ref = source["secretKeyRef"]
            known = ref["name"] == ENV_SECRET and ref["key"] in secrets
            value = secret_ref(secrets[ref["key"]]) if known else f"{{secret {ref['name']}/{ref['key']}}}"
        elif "configMapKeyRef" in source:
            ref = source["configMapKeyRef"]
            value = configs.get(ref["name"], {}).get(ref["key"], f"{{missing {ref['name']}/{ref['key']}}}")
        else:
            value = f"{{field:{source['fieldRef']['fieldPath']}}}"
        env[item["name"]] = value
    return env


def k8s_differences(platform: Platform, docs: list[dict[str, Any]]) -> list[str]:
    """How deploy/k8s differs from the description."""
    problems: list[str] = []
    secrets = platform.secret_variables()
    configs = {d["metadata"]["name"]: d.get("data", {}) for d in docs if d["kind"] == "ConfigMap"}
    workloads = {d["metadata"]["name"]: d for d in docs if d["kind"] in ("Deployment", "StatefulSet")}
    claimed: set[str] = set()
    used_secrets: set[str] = set()
    for name, service in platform.services.items():
        if "k8s" not in service.in_:
            continue
        module = service.module or f"services.{name}"
        for workload_name in service.workloads.get("k8s", [name]):
            workload = workloads.get(workload_name)
            if workload is None:
                problems.append(f"k8s lacks workload {workload_name} ({name})")
                continue
            claimed.add(workload_name)
            pod = workload["spec"]["template"]
            container = pod["spec"]["containers"][0]
            if container.get("command", [])[:3] != ["python", "-m", module]:
                problems.append(f"k8s {workload_name}: runs {container.get('command')}, not python -m {module}")
            group = pod["metadata"]["labels"].get("inus.io/asset-group", "")
            wanted = {k: v.replace("{group}", group) for k, v in platform.env(name, "k8s").items()}
            actual = _k8s_env(container, configs, secrets)
            used_secrets |= {m for text in actual.values() for m in SECRET_REF.findall(text)}
            problems += _env_differences(f"k8s {workload_name}", wanted, actual)
            declared = {(p["containerPort"], p.get("protocol", "TCP")) for p in container.get("ports", [])}
            needed = {(p.port, p.protocol) for p in service.ports.values() if not p.site}
            allowed = needed | {(p.port, p.protocol) for p in service.ports.values() if p.site}
            if not needed <= declared <= allowed:
                problems.append(f"k8s {workload_name}: declares ports {sorted(declared)}, described {sorted(needed)}")
    for workload_name, workload in workloads.items():
        command = workload["spec"]["template"]["spec"]["containers"][0].get("command", [])
        if command[:2] == ["python", "-m"] and workload_name not in claimed:
            problems.append(f"k8s runs {workload_name} ({command[2]}), which the description lacks")
    outside = ("LoadBalancer", "NodePort")
    exposed = {d["metadata"]["name"] for d in docs if d["kind"] == "Service" and d["spec"].get("type") in outside}
    wanted_exposed = {
        workload
        for name, service in platform.services.items()
        if any("k8s" in p.publish for p in service.ports.values())
        for workload in service.workloads.get("k8s", [name])
    }
    if exposed != wanted_exposed:
        problems.append(f"k8s exposes Services {sorted(exposed)}, the description {sorted(wanted_exposed)}")
    k8s_services = {d["metadata"]["name"]: d for d in docs if d["kind"] == "Service"}
    for server_name, server in platform.servers.items():
        found = k8s_services.get(server.names["k8s"])
        ports = {p["port"] for p in found["spec"]["ports"]} if found else set()
        if not {p.port for p in server.ports.values()} <= ports:
            problems.append(f"k8s Service {server.names['k8s']} ({server_name}) serves {sorted(ports)}")
    template = next((d for d in docs if d["kind"] == "Secret" and d["metadata"]["name"] == ENV_SECRET), {})
    keys = set(template.get("stringData", {}))
    wanted_keys = {variable for variable, name in secrets.items() if name in used_secrets}
    if keys != wanted_keys:
        problems.append(f"k8s Secret {ENV_SECRET} holds {sorted(keys ^ wanted_keys)} differently from what pods read")
    return problems


def stack_differences(platform: Platform, children: list[ChildConfig]) -> list[str]:
    """How the local stack's children differ from the description."""
    problems: list[str] = []
    started = {child.name: child for child in children if child.name not in ONE_SHOTS}
    described = {name for name, s in platform.services.items() if "stack" in s.in_}
    for name in sorted(set(started) ^ described):
        problems.append(f"stack child {name}: {'not described' if name in started else 'not started'}")
    for name in sorted(set(started) & described):
        port = os.environ.get("INUS_INGEST_WHEP_PORT") or str(platform.services["ingest"].ports["whep"].port)
        env = platform.env(name, "stack")
        wanted = {k: v.replace(REPO_DIR, str(ROOT)).replace(WHEP_PORT, port) for k, v in env.items()}
        problems += _env_differences(f"stack {name}", wanted, started[name].env)
    for (service, port), (settings, field) in DEFAULT_PORTS.items():
        default = settings.model_fields[field].default
        if platform.services[service].ports[port].port != default:
            problems.append(f"stack {service}: listens on {default}, not on the described {port} port")
    for server, port, field in (("broker", "mqtt", "mqtt_port"), ("mongo", "mongodb", "mongo_port")):
        default = StackSettings.model_fields[field].default
        if platform.servers[server].ports[port].port != default:
            problems.append(f"stack {server}: starts on {default}, not on the described {port} port")
    return problems


def account_differences(platform: Platform, env: dict[str, str]) -> list[str]:
    """Broker users per role in .env.example (what broker-init and EMQX's users are made from) and secrets."""
    problems = []
    for role, users in platform.accounts.items():
        listed = [u for u in env.get(f"INUS_BROKER_{role.upper()}_USERS", "").replace(",", " ").split() if u]
        if listed != users:
            problems.append(f".env.example {role} users {listed}, the description {users}")
    for variable in sorted(set(platform.secret_variables()) - set(env)):
        problems.append(f".env.example lacks secret {variable}")
    return problems


@dataclass
class Deployments:
    """The description and the three deployments as loaded (the mutation tests change a copy)."""

    platform: Platform
    compose: dict[str, Any]
    env: dict[str, str]
    k8s: list[dict[str, Any]]
    stack: list[ChildConfig]


def differences(d: Deployments) -> list[str]:
    """Every difference between the three deployments and the description."""
    return [
        *compose_differences(d.platform, d.compose, d.env),
        *k8s_differences(d.platform, d.k8s),
        *stack_differences(d.platform, d.stack),
        *account_differences(d.platform, d.env),
    ]


def current() -> Deployments:
    return Deployments(load_platform(), compose_file(), env_example(), k8s_documents(), stack_children())


# --- the checks -----------------------------------------------------------------------------------------------


def test_the_stack_compose_and_kubernetes_match_the_description() -> None:
    assert differences(current()) == []


def test_every_described_setting_is_read_by_its_service() -> None:
    """pydantic-settings ignores an unknown variable, so one misspelt or removed setting would pass silently."""
    platform = load_platform()
    unread = []
    for name in platform.services:
        for target in ("stack", "compose", "k8s"):
            for key in platform.env(name, target):
                prefix = max((p for p in SETTINGS if key.startswith(p)), key=len, default=None)
                if prefix is not None and key.removeprefix(prefix).lower() not in SETTINGS[prefix].model_fields:
                    unread.append(f"{name} ({target}): {key}")
    assert unread == []


def test_one_origin_faces_the_officer_and_no_csp_connect_source_is_set() -> None:
    platform = load_platform()
    origins = [(n, p) for n, s in platform.services.items() for p, port in s.ports.items() if port.origin]
    assert origins == [("backend", "http")]
    published_http = [
        (n, p) for n, s in platform.services.items() for p, port in s.ports.items() if port.publish.get("k8s")
    ]
    assert published_http == origins, "Kubernetes exposes the officer's origin and nothing else"
    assert not platform.services["ingest"].ports["whep"].publish, "WHEP signalling goes through the back end"
    texts = [COMPOSE.read_text(encoding="utf-8"), DESCRIPTION.read_text(encoding="utf-8")]
    texts += [path.read_text(encoding="utf-8") for path in K8S.glob("*.yaml")]
    assert not any("CSP_CONNECT_SRC" in text for text in texts)


def test_the_whep_proxy_and_ingest_share_one_secret() -> None:
    platform = load_platform()
    backend = platform.services["backend"].settings["INUS_BACKEND_WHEP_UPSTREAM_TOKEN"]
    ingest = platform.services["ingest"].settings["INUS_INGEST_WHEP_TOKEN"]
    assert backend.secret == ingest.secret == "whep-token"
    assert platform.generated_secrets() == ["whep-token"], "the stack runs the same token path as a deployment"
    for target in ("stack", "compose", "k8s"):
        assert platform.env("backend", target)["INUS_BACKEND_WHEP_UPSTREAM_TOKEN"] == secret_ref("whep-token")
        assert platform.env("ingest", target)["INUS_INGEST_WHEP_TOKEN"] == secret_ref("whep-token")


def test_host_networked_ingest_reaches_the_broker_and_the_back_end_reaches_it() -> None:
    platform = load_platform()
    compose = platform.env("ingest", "compose")
    assert compose["MQTT_URL"] == platform.broker["compose_host"]
    assert platform.servers["broker"].ports["mqtt"].publish == {"compose": "loopback"}
    assert compose["INUS_INGEST_WHEP_HOST"] == platform.compose_gateway
    assert compose["INUS_INGEST_WHEP_PUBLIC_URL"] == f"http://{platform.compose_gateway}:8889"
    # the simulated assets stream to host-networked ingest on the gateway, to the ports the demo's asset file opens
    demo = load_assets(ROOT / "services/ingest/assets.demo.yaml").config
    listened = {port for _, port in udp_ports(demo.assets)}
    ingest_udp = {name: p.port for name, p in platform.services["ingest"].ports.items() if p.protocol == "UDP"}
    described = UdpPorts(ingest_udp, {})  # the stack's {udp:NAME} where no port is taken
    for sim in ("sim-uav1", "sim-mast1"):
        for target in ("compose", "stack"):
            env = platform.env(sim, target)
            assert env["INUS_SIM_WORLD_OUTPUT"] == "stream"
            sent = [
                described.expand(env[k]) for k in ("INUS_SIM_WORLD_VIDEO_UDP", "INUS_SIM_WORLD_MAVLINK_UDP") if k in env
            ]
            host = platform.compose_gateway if target == "compose" else "127.0.0.1"
            assert all(a.startswith(f"{host}:") and int(a.rsplit(":", 1)[1]) in listened for a in sent), sent
    ingest_ports = {p.port for p in platform.services["ingest"].ports.values() if p.protocol == "UDP"}
    assert listened <= ingest_ports


def test_the_stack_fills_in_one_generated_secret_per_run(tmp_path: Path) -> None:
    settings = StackSettings(mqtt_url=None, mongo_uri=None, tak_url=None)
    stack = Stack(settings, PrefixedPrinter(color=False))
    endpoints = Endpoints("mqtt://127.0.0.1:1", "mongodb://127.0.0.1:2")
    wanted = [c for c in settings.children if c.name in ("backend", "ingest")]
    specs = {c.name: stack._child_spec(c, endpoints, tmp_path) for c in wanted}
    env = {name: spec.env for name, spec in specs.items() if spec is not None}
    token = env["ingest"]["INUS_INGEST_WHEP_TOKEN"]
    assert token == env["backend"]["INUS_BACKEND_WHEP_UPSTREAM_TOKEN"] and len(token) >= 32
    assert "{" not in env["backend"]["INUS_BACKEND_BASEMAP_DIRS"]
    other = Stack(settings, PrefixedPrinter(color=False))
    assert other.secrets["whep-token"] != token, "a new value each run"


def test_the_description_refuses_an_unexplained_gap_and_an_unknown_secret() -> None:
    data = description()
    data["services"]["ingest"]["settings"]["INUS_INGEST_INSTANCE"].pop("why")
    with pytest.raises(ValidationError, match="say why"):
        Platform.model_validate(data)
    data = description()
    data["services"]["backend"]["settings"]["INUS_BACKEND_WHEP_UPSTREAM_TOKEN"]["secret"] = "whep"
    with pytest.raises(ValidationError, match="unknown secret"):
        Platform.model_validate(data)


# --- each difference is seen ----------------------------------------------------------------------------------


def _compose(edit: Any) -> Any:
    def mutate(state: Deployments) -> None:
        edit(state.compose["services"])

    return mutate


def _k8s(kind: str, name: str, edit: Any) -> Any:
    def mutate(state: Deployments) -> None:
        edit(next(d for d in state.k8s if d["kind"] == kind and d["metadata"]["name"] == name))

    return mutate


def _container(doc: dict[str, Any]) -> dict[str, Any]:
    container: dict[str, Any] = doc["spec"]["template"]["spec"]["containers"][0]
    return container


def _drop_env(name: str) -> Any:
    return lambda doc: _container(doc).__setitem__("env", [e for e in _container(doc)["env"] if e["name"] != name])


def _secret_key(name: str, key: str) -> Any:
    def edit(doc: dict[str, Any]) -> None:
        item = next(e for e in _container(doc)["env"] if e["name"] == name)
        item["valueFrom"]["secretKeyRef"]["key"] = key

    return edit


def _description(edit: Any) -> Any:
    def mutate(state: Deployments) -> None:
        data = description()
        edit(data)
        state.platform = Platform.model_validate(data)

    return mutate


def _stack_env(name: str, key: str, value: str) -> Any:
    def mutate(state: Deployments) -> None:
        state.stack = [
            c.model_copy(update={"env": {**c.env, key: value}}) if c.name == name else c for c in state.stack
        ]

    return mutate


MUTATIONS = {
    "compose backend without the WHEP upstream token": (
        _compose(lambda s: s["backend"]["environment"].pop("INUS_BACKEND_WHEP_UPSTREAM_TOKEN")),
        "lacks INUS_BACKEND_WHEP_UPSTREAM_TOKEN",
    ),
    "compose back end's token from another secret": (
        _compose(
            lambda s: s["backend"]["environment"].__setitem__(
                "INUS_BACKEND_WHEP_UPSTREAM_TOKEN", "${INUS_BROKER_PASSWORD_BACKEND:?}"
            )
        ),
        "INUS_BACKEND_WHEP_UPSTREAM_TOKEN='{secret.broker-backend}'",
    ),
    "compose secret with a default": (
        _compose(lambda s: s["ingest"]["environment"].__setitem__("INUS_INGEST_WHEP_TOKEN", "${INUS_WHEP_TOKEN:-x}")),
        "must be ${INUS_WHEP_TOKEN:?...}",
    ),
    "compose publishes WHEP": (
        _compose(lambda s: s["backend"]["ports"].append("8889:8889")),
        "compose backend: publishes",
    ),
    "compose publishes plain MQTT to every interface": (
        _compose(lambda s: s["mosquitto"].__setitem__("ports", ["1883:1883", "8883:8883"])),
        "compose mosquitto: publishes",
    ),
    "compose ingest on the bridge network": (
        _compose(lambda s: s["ingest"].pop("network_mode")),
        "network_mode",
    ),
    "compose ingest logs in as another account": (
        _compose(lambda s: s["ingest"]["environment"].__setitem__("INUS_MQTT_USERNAME", "detection")),
        "INUS_MQTT_USERNAME='detection'",
    ),
    "compose sets a CSP connect source": (
        _compose(lambda s: s["backend"]["environment"].__setitem__("INUS_BACKEND_CSP_CONNECT_SRC", '["*"]')),
        "sets INUS_BACKEND_CSP_CONNECT_SRC",
    ),
    "compose runs an undescribed service": (
        _compose(lambda s: s.__setitem__("extra", {"command": ["python", "-m", "services.extra"]})),
        "compose runs extra",
    ),
    "k8s ingest group without the WHEP token": (
        _k8s("Deployment", "ingest-mast", _drop_env("INUS_INGEST_WHEP_TOKEN")),
        "k8s ingest-mast: lacks INUS_INGEST_WHEP_TOKEN",
    ),
    "k8s back end's token from another key": (
        _k8s("StatefulSet", "backend", _secret_key("INUS_BACKEND_WHEP_UPSTREAM_TOKEN", "INUS_BROKER_PASSWORD_INGEST")),
        "{secret.broker-ingest}",
    ),
    "k8s WHEP exposed outside the cluster": (
        _k8s("Service", "ingest-air", lambda d: d["spec"].__setitem__("type", "LoadBalancer")),
        "k8s exposes Services",
    ),
    "k8s back end declares another port": (
        _k8s("StatefulSet", "backend", lambda d: _container(d)["ports"].append({"name": "x", "containerPort": 9000})),
        "k8s backend: declares ports",
    ),
    "k8s secret template lacks the WHEP token": (
        _k8s("Secret", "inus-env", lambda d: d["stringData"].pop("INUS_WHEP_TOKEN")),
        "k8s Secret inus-env",
    ),
    "stack child with an extra setting": (
        _stack_env("backend", "INUS_BACKEND_CSP_CONNECT_SRC", '["http://127.0.0.1:8889"]'),
        "stack backend: sets INUS_BACKEND_CSP_CONNECT_SRC",
    ),
    "description with a setting the deployments lack": (
        _description(
            lambda d: d["services"]["detection"]["settings"].__setitem__("INUS_DETECTION_X", {"value": "1", "why": "-"})
        ),
        "lacks INUS_DETECTION_X",
    ),
    "description with another account role list": (
        _description(lambda d: d["accounts"].__setitem__("readonly", [])),
        "readonly users",
    ),
    "description with another port": (
        _description(lambda d: d["services"]["backend"]["ports"]["http"].__setitem__("port", 8081)),
        "stack backend: listens on 8080",
    ),
    "description with another broker port": (
        _description(lambda d: d["servers"]["broker"]["ports"]["mqtt"].__setitem__("port", 1884)),
        "stack broker: starts on 1883",
    ),
}


@pytest.mark.parametrize("mutation", sorted(MUTATIONS))
def test_a_difference_in_any_deployment_is_reported(mutation: str) -> None:
    mutate, expected = MUTATIONS[mutation]
    state = copy.deepcopy(current())
    mutate(state)
    found = differences(state)
    assert any(expected in problem for problem in found), found
