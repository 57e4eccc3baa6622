"""Static checks of deploy/k8s/ (no cluster runs here): schemas, references, images, commands, env, probes, ports."""

from __future__ import annotations

import copy
import functools
import importlib.util
import json
import os
import re
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from pydantic_settings import BaseSettings

from broker.accounts import AccountSettings
from services.backend.config import BackendSettings
from services.detection.config import DetectionSettings
from services.events.config import EventsSettings
from services.ingest.assets_loader import load_assets
from services.ingest.config import IngestSettings
from services.localization.config import LocalizationSettings
from services.tracking.config import TrackingSettings
from services.usv_fusion.config import FusionSettings
from shared.bus.config import BusSettings
from shared.geometry.camera import CalibrationFile

ROOT = Path(__file__).resolve().parents[3]
K8S = ROOT / "deploy" / "k8s"
DOCKER = ROOT / "deploy" / "docker"
TEMPLATE = K8S / "secrets.template.yaml"
KUBERNETES_VERSION = "1.30"
OFFICIAL_IMAGES = {"mongo:7", "emqx/emqx:5.8.6"}
PYTHON_UID = 10001
WORKLOADS = {"Deployment", "StatefulSet", "Job"}
KNOWN_KINDS = {
    ("v1", "Namespace"),
    ("v1", "ConfigMap"),
    ("v1", "Secret"),
    ("v1", "Service"),
    ("v1", "PersistentVolumeClaim"),
    ("apps/v1", "Deployment"),
    ("apps/v1", "StatefulSet"),
    ("batch/v1", "Job"),
    ("autoscaling/v2", "HorizontalPodAutoscaler"),
    ("policy/v1", "PodDisruptionBudget"),
    ("networking.k8s.io/v1", "NetworkPolicy"),
}
SETTINGS: dict[str, type[BaseSettings]] = {
    "INUS_BACKEND_": BackendSettings,
    "INUS_DETECTION_": DetectionSettings,
    "INUS_LOCALIZATION_": LocalizationSettings,
    "INUS_TRACKING_": TrackingSettings,
    "INUS_INGEST_": IngestSettings,
    "INUS_USV_FUSION_": FusionSettings,
    "INUS_EVENTS_": EventsSettings,
    "INUS_MQTT_": BusSettings,
}
"""Environment prefix -> the settings class that reads it (extra='forbid' is not applied to environment
variables, so a misspelt variable would be ignored silently: every one must name a field)."""
POD_FIELDS = {"metadata.name": "pod-0", "metadata.namespace": "inus"}
NAME = re.compile(r"^[a-z0-9]([-a-z0-9]*[a-z0-9])?$")
VAR_REF = re.compile(r"\$\(([A-Za-z_][A-Za-z0-9_]*)\)")
STRONG = "k8s-Test-Secret-9f3Q"


@functools.cache
def load(path: Path) -> list[dict[str, Any]]:
    """The documents of one manifest file (empty ones skipped); shared between tests, so never modified."""
    return [doc for doc in yaml.safe_load_all(path.read_text(encoding="utf-8")) if doc]


@functools.cache
def kustomization() -> dict[str, Any]:
    data = yaml.safe_load((K8S / "kustomization.yaml").read_text(encoding="utf-8"))
    assert isinstance(data, dict)
    return data


@functools.cache
def applied() -> list[dict[str, Any]]:
    """Every resource ``kubectl apply -k deploy/k8s`` creates."""
    return [doc for name in kustomization()["resources"] for doc in load(K8S / name)]


def templates() -> list[dict[str, Any]]:
    return load(TEMPLATE)


def by_kind(kind: str, docs: list[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    return [d for d in (applied() if docs is None else docs) if d["kind"] == kind]


def one(kind: str, name: str) -> dict[str, Any]:
    found = [d for d in applied() if d["kind"] == kind and d["metadata"]["name"] == name]
    assert len(found) == 1, f"{kind}/{name}: {len(found)} found"
    return found[0]


def pod_specs() -> Iterator[tuple[dict[str, Any], dict[str, Any]]]:
    """(workload, its pod template) for every Deployment, StatefulSet and Job."""
    for doc in applied():
        if doc["kind"] in WORKLOADS:
            yield doc, doc["spec"]["template"]


def containers(pod: dict[str, Any], *, init: bool = True) -> list[dict[str, Any]]:
    spec = pod["spec"]
    return list(spec.get("initContainers", []) if init else []) + list(spec["containers"])


def python_module(container: dict[str, Any]) -> str | None:
    command = container.get("command") or []
    return command[2] if command[:2] == ["python", "-m"] else None


def module_runs(module: str) -> bool:
    spec = importlib.util.find_spec(module)
    if spec is not None and spec.submodule_search_locations is not None:
        spec = importlib.util.find_spec(f"{module}.__main__")
    return spec is not None


def selects(selector: dict[str, str], labels: dict[str, str]) -> bool:
    return all(labels.get(k) == v for k, v in selector.items())


@functools.cache
def config_values() -> dict[str, dict[str, str]]:
    return {d["metadata"]["name"]: d["data"] for d in by_kind("ConfigMap")}


def secret_keys() -> dict[str, set[str]]:
    return {d["metadata"]["name"]: set(d.get("stringData", {})) | set(d.get("data", {})) for d in templates()}


def resolved_env(container: dict[str, Any], pod_index: int = 0) -> dict[str, str]:
    """The container's environment as the kubelet would set it, with made-up secret values."""
    configs = config_values()
    env: dict[str, str] = {}
    for item in container.get("env", []):
        source = item.get("valueFrom")
        if source is None:
            value = VAR_REF.sub(lambda m: env[m.group(1)], str(item["value"]))
        elif "secretKeyRef" in source:
            value = "admin" if item["name"].endswith("_USER") else STRONG
        elif "configMapKeyRef" in source:
            ref = source["configMapKeyRef"]
            value = configs[ref["name"]][ref["key"]]
        else:
            path = source["fieldRef"]["fieldPath"]
            value = str(pod_index) if "pod-index" in path else POD_FIELDS[path]
        env[item["name"]] = value
    return env


# --- parsing, schemas, the kustomization --------------------------------------------------------------------


def test_every_manifest_parses_and_the_kustomization_lists_them_except_the_secret_template() -> None:
    files = {p.name for p in K8S.glob("*.yaml")} - {"kustomization.yaml"}
    resources = kustomization()["resources"]
    assert len(resources) == len(set(resources))
    assert set(resources) == files - {TEMPLATE.name}, "applying the secret template would blank the real secrets"
    assert kustomization()["namespace"] == "inus"
    for name in files:
        assert load(K8S / name), f"{name} holds no document"


def test_every_resource_has_a_known_kind_and_a_valid_unique_name() -> None:
    seen: set[tuple[str, str]] = set()
    for doc in applied() + templates():
        assert (doc["apiVersion"], doc["kind"]) in KNOWN_KINDS, (doc["apiVersion"], doc["kind"])
        name = doc["metadata"]["name"]
        assert NAME.match(name) and len(name) <= 63, name
        assert (doc["kind"], name) not in seen, f"{doc['kind']}/{name} defined twice"
        seen.add((doc["kind"], name))
        assert "namespace" not in doc["metadata"], "the kustomization sets the namespace"


def test_manifests_validate_against_the_kubernetes_schemas() -> None:
    validator = pytest.importorskip("kubernetes_validate", reason="pip install kubernetes-validate (offline schemas)")
    for doc in applied() + templates():
        validator.validate(doc, KUBERNETES_VERSION, strict=True)


def test_the_schema_check_refuses_a_misspelt_field() -> None:
    validator = pytest.importorskip("kubernetes_validate")
    broken = copy.deepcopy(one("Deployment", "detection"))
    broken["spec"]["template"]["spec"]["containers"][0]["readinesProbe"] = broken["spec"]["template"]["spec"][
        "containers"
    ][0].pop("readinessProbe")
    with pytest.raises(validator.ValidationError):
        validator.validate(broken, KUBERNETES_VERSION, strict=True)


# --- labels, selectors and references -----------------------------------------------------------------------


def test_workload_selectors_match_their_pod_labels() -> None:
    for workload, pod in pod_specs():
        if workload["kind"] == "Job":
            continue
        selector = workload["spec"]["selector"]["matchLabels"]
        assert selects(selector, pod["metadata"]["labels"]), workload["metadata"]["name"]


def test_services_select_pods_and_target_ports_they_declare() -> None:
    pods = [pod for _, pod in pod_specs()]
    for service in by_kind("Service"):
        selector = service["spec"]["selector"]
        matched = [p for p in pods if selects(selector, p["metadata"]["labels"])]
        assert matched, f"Service {service['metadata']['name']} selects no pod"
        for port in service["spec"].get("ports", []):
            target = port["targetPort"]
            for pod in matched:
                declared = {(c.get("name"), c["containerPort"]) for k in containers(pod) for c in k.get("ports", [])}
                assert any(target in pair for pair in declared), f"{service['metadata']['name']}: {target}"


def test_statefulsets_name_an_existing_headless_service() -> None:
    headless = {s["metadata"]["name"]: s for s in by_kind("Service") if s["spec"].get("clusterIP") == "None"}
    for sts in by_kind("StatefulSet"):
        service = headless.get(sts["spec"]["serviceName"])
        assert service is not None, sts["metadata"]["name"]
        assert selects(service["spec"]["selector"], sts["spec"]["template"]["metadata"]["labels"])


def test_autoscaler_and_disruption_budgets_target_existing_workloads() -> None:
    hpa = one("HorizontalPodAutoscaler", "detection")
    target = hpa["spec"]["scaleTargetRef"]
    workload = one(target["kind"], target["name"])
    assert 1 <= hpa["spec"]["minReplicas"] <= hpa["spec"]["maxReplicas"]
    assert [m["resource"]["name"] for m in hpa["spec"]["metrics"]] == ["cpu"]
    for container in workload["spec"]["template"]["spec"]["containers"]:
        assert "cpu" in container["resources"]["requests"], "CPU utilisation needs a CPU request"
    for pdb in by_kind("PodDisruptionBudget"):
        selector = pdb["spec"]["selector"]["matchLabels"]
        assert any(selects(selector, p["metadata"]["labels"]) for _, p in pod_specs()), pdb["metadata"]["name"]


def test_network_policies_select_pods_and_name_their_ports() -> None:
    pods = [pod for _, pod in pod_specs()]
    open_to_all: list[str] = []
    for policy in by_kind("NetworkPolicy"):
        selector = policy["spec"]["podSelector"].get("matchLabels", {})
        matched = [p for p in pods if selects(selector, p["metadata"]["labels"])]
        assert matched, policy["metadata"]["name"]
        for rule in policy["spec"].get("ingress", []):
            if "from" not in rule:
                open_to_all += [p["metadata"]["labels"]["app.kubernetes.io/name"] for p in matched]
            for port in [p for p in rule.get("ports", []) if "port" in p]:  # without one: every port
                names = {c.get("name") for p in matched for k in containers(p) for c in k.get("ports", [])}
                assert port["port"] in names, f"{policy['metadata']['name']}: port {port['port']}"
    assert set(open_to_all) == {"backend"}, "only the back end may be reached from outside the namespace"
    exposed = [
        s["metadata"]["name"] for s in by_kind("Service") if s["spec"].get("type") in ("LoadBalancer", "NodePort")
    ]
    assert exposed == ["backend"]
    assert by_kind("NetworkPolicy")[0]["spec"] == {"podSelector": {}, "policyTypes": ["Ingress"]}


# --- images and commands ------------------------------------------------------------------------------------


def test_every_image_is_built_from_deploy_docker_or_official() -> None:
    tags = {image["name"]: image["newTag"] for image in kustomization()["images"]}
    used: set[str] = set()
    for workload, pod in pod_specs():
        for container in containers(pod):
            image = container["image"]
            if image in OFFICIAL_IMAGES:
                continue
            name, _, tag = image.partition(":")
            assert name.startswith("inus/"), f"{workload['metadata']['name']}: unknown image {image}"
            assert (DOCKER / f"{name.removeprefix('inus/')}.Dockerfile").is_file(), image
            assert tags.get(name) == tag, f"{image}: the kustomization's tag for {name} is {tags.get(name)}"
            used.add(name)
    assert used == set(tags), "the kustomization retags exactly the images the manifests use"
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text(encoding="utf-8"))
    assert compose["services"]["mongo"]["image"] in OFFICIAL_IMAGES


def test_every_command_and_probe_module_exists_in_the_tree() -> None:
    for workload, pod in pod_specs():
        for container in containers(pod):
            commands = [container.get("command") or []]
            for probe in ("readinessProbe", "livenessProbe"):
                commands.append(container.get(probe, {}).get("exec", {}).get("command", []))
            for command in commands:
                module = python_module({"command": command})
                if module is not None:
                    assert module_runs(module), f"{workload['metadata']['name']}: python -m {module}"


def test_each_python_service_runs_the_image_of_its_own_name() -> None:
    for workload, pod in pod_specs():
        for container in containers(pod, init=False):
            module = python_module(container)
            if module is None:
                continue
            service = module.removeprefix("services.")
            assert container["image"].startswith(f"inus/{service}:"), workload["metadata"]["name"]
            dockerfile = (DOCKER / f"{service}.Dockerfile").read_text(encoding="utf-8")
            assert f'"-m", "{module}"' in dockerfile


# --- environment --------------------------------------------------------------------------------------------


def test_every_referenced_secret_and_config_key_is_defined() -> None:
    secrets, configs = secret_keys(), config_values()
    for workload, pod in pod_specs():
        for container in containers(pod):
            for item in container.get("env", []):
                source = item.get("valueFrom", {})
                if "secretKeyRef" in source:
                    ref = source["secretKeyRef"]
                    assert ref["key"] in secrets.get(ref["name"], set()), f"{workload['metadata']['name']}: {ref}"
                if "configMapKeyRef" in source:
                    ref = source["configMapKeyRef"]
                    assert ref["key"] in configs.get(ref["name"], {}), f"{workload['metadata']['name']}: {ref}"
        for volume in pod["spec"].get("volumes", []):
            if "secret" in volume:
                assert volume["secret"]["secretName"] in secrets
            if "configMap" in volume:
                assert volume["configMap"]["name"] in configs
            for source in volume.get("projected", {}).get("sources", []):
                ref = source["configMap"]
                for item in ref["items"]:
                    assert item["key"] in configs[ref["name"]], item


def test_secret_templates_hold_no_values_and_cover_the_env_file() -> None:
    for secret in templates():
        assert all(v == "" for v in secret["stringData"].values()), secret["metadata"]["name"]
        assert "data" not in secret
    env_keys = secret_keys()["inus-env"]
    example = ROOT / ".env.example"
    documented = {line.partition("=")[0] for line in example.read_text().splitlines() if "=" in line and line[0] != "#"}
    assert env_keys <= documented, "inus-env is created from .env: it can only hold .env's keys"


def test_dependent_variables_are_defined_before_use() -> None:
    for workload, pod in pod_specs():
        for container in containers(pod):
            defined: set[str] = set()
            for item in container.get("env", []):
                for name in VAR_REF.findall(str(item.get("value", ""))):
                    assert name in defined, f"{workload['metadata']['name']}: $({name}) before its definition"
                defined.add(item["name"])


def test_every_platform_variable_names_a_settings_field_and_validates(monkeypatch: pytest.MonkeyPatch) -> None:
    for workload, pod in pod_specs():
        for container in containers(pod, init=False):
            if python_module(container) is None:
                continue
            env = resolved_env(container)
            for key in [k for k in list(os.environ) if k.startswith("INUS_") or k == "MQTT_URL"]:
                monkeypatch.delenv(key)
            for key, value in env.items():
                monkeypatch.setenv(key, value)
            used = {prefix for prefix in SETTINGS for key in env if key.startswith(prefix)}
            for key in env:
                prefix = max((p for p in SETTINGS if key.startswith(p)), key=len, default=None)
                if prefix is None:
                    continue
                field = key.removeprefix(prefix).lower().split("__")[0]
                assert field in SETTINGS[prefix].model_fields, (
                    f"{workload['metadata']['name']}: {key} is read by no one"
                )
            for prefix in used:
                SETTINGS[prefix]()
            assert BusSettings().credentials() == (env["INUS_MQTT_USERNAME"], STRONG)


# --- probes, resources, security ----------------------------------------------------------------------------


def test_long_running_containers_have_probes_and_python_ones_probe_themselves() -> None:
    for workload, pod in pod_specs():
        if workload["kind"] == "Job":
            continue
        for container in containers(pod, init=False):
            name = workload["metadata"]["name"]
            assert "readinessProbe" in container and "livenessProbe" in container, name
            module = python_module(container)
            if module is None or module == "services.backend":
                continue
            for probe in ("readinessProbe", "livenessProbe"):
                command = container[probe]["exec"]["command"]
                assert command == ["python", "-m", "services.stack.probe", module.removeprefix("services.")], name
    backend = one("StatefulSet", "backend")["spec"]["template"]["spec"]["containers"][0]
    assert backend["readinessProbe"]["httpGet"]["path"] == "/health"


def quantity(value: str | int) -> float:
    """A Kubernetes CPU or memory quantity as a number (cores, bytes)."""
    text = str(value)
    units = {"m": 1e-3, "Ki": 2**10, "Mi": 2**20, "Gi": 2**30}
    for suffix, factor in units.items():
        if text.endswith(suffix):
            return float(text.removesuffix(suffix)) * factor
    return float(text)


def test_every_container_requests_and_limits_cpu_and_memory() -> None:
    for workload, pod in pod_specs():
        for container in containers(pod):
            resources = container["resources"]
            for kind in ("cpu", "memory"):
                request, limit = resources["requests"][kind], resources["limits"][kind]
                assert quantity(request) <= quantity(limit), f"{workload['metadata']['name']} {kind}"


def test_every_pod_runs_non_root_under_the_restricted_pod_security_standard() -> None:
    namespace = by_kind("Namespace")[0]
    assert namespace["metadata"]["labels"]["pod-security.kubernetes.io/enforce"] == "restricted"
    dockerfile_uid = re.search(r"--uid (\d+)", (DOCKER / "detection.Dockerfile").read_text(encoding="utf-8"))
    assert dockerfile_uid is not None and int(dockerfile_uid.group(1)) == PYTHON_UID
    for workload, pod in pod_specs():
        spec = pod["spec"]
        name = workload["metadata"]["name"]
        assert spec["securityContext"]["runAsNonRoot"] is True, name
        assert spec["securityContext"]["runAsUser"] != 0, name
        assert spec["securityContext"]["seccompProfile"]["type"] == "RuntimeDefault", name
        assert spec.get("enableServiceLinks") is False, f"{name}: service links would add *_PORT variables"
        if any(python_module(c) for c in spec["containers"]):
            assert spec["securityContext"]["runAsUser"] == PYTHON_UID, name
        for container in containers(pod):
            context = container["securityContext"]
            assert context["allowPrivilegeEscalation"] is False, name
            assert context["capabilities"]["drop"] == ["ALL"], name
            if python_module(container):
                assert context["readOnlyRootFilesystem"] is True, name


def test_ports_do_not_clash() -> None:
    for workload, pod in pod_specs():
        declared = [(p["containerPort"], p.get("protocol", "TCP")) for c in containers(pod) for p in c.get("ports", [])]
        names = [p["name"] for c in containers(pod) for p in c.get("ports", []) if "name" in p]
        assert len(declared) == len(set(declared)), workload["metadata"]["name"]
        assert len(names) == len(set(names)), workload["metadata"]["name"]
        for container in containers(pod, init=False):
            env = resolved_env(container)
            if "INUS_BACKEND_PORT" in env:
                assert (int(env["INUS_BACKEND_PORT"]), "TCP") in declared
            if "INUS_INGEST_WHEP_PORT" in env:
                assert (int(env["INUS_INGEST_WHEP_PORT"]), "TCP") in declared
    for service in by_kind("Service"):
        ports = [(p["port"], p.get("protocol", "TCP")) for p in service["spec"].get("ports", [])]
        assert len(ports) == len(set(ports)), service["metadata"]["name"]


# --- the stateful parts: tracking partitions, ingest groups, MongoDB, EMQX -------------------------------------


def test_tracking_partitions_are_the_statefulset_ordinals_and_cover_every_camera(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    sts = one("StatefulSet", "tracking")
    container = sts["spec"]["template"]["spec"]["containers"][0]
    env_items = {item["name"]: item for item in container["env"]}
    assert env_items["INUS_TRACKING_PARTITION"]["valueFrom"]["fieldRef"]["fieldPath"] == (
        "metadata.labels['apps.kubernetes.io/pod-index']"
    )
    replicas = sts["spec"]["replicas"]
    assert int(env_items["INUS_TRACKING_PARTITIONS"]["value"]) == replicas, "scale partitions with replicas"
    instances = []
    for ordinal in range(replicas):
        for key, value in resolved_env(container, ordinal).items():
            monkeypatch.setenv(key, value)
        instances.append(TrackingSettings())
    assert [s.partition for s in instances] == list(range(replicas))
    cameras = [f"asset{a}/cam{c}" for a in range(20) for c in range(3)] + ["uav1/rgb", "mast1/thermal"]
    for camera in cameras:
        owners = [s for s in instances if s.serves(*camera.split("/"))]
        assert len(owners) == 1, camera
        assert owners[0].partition == zlib.crc32(camera.encode()) % replicas


def test_each_ingest_group_loads_its_assets_and_calibrations(tmp_path: Path) -> None:
    deployments = [d for d in by_kind("Deployment") if d["metadata"]["name"].startswith("ingest-")]
    assert len(deployments) >= 2
    served: list[str] = []
    for deployment in deployments:
        assert deployment["spec"]["replicas"] == 1 and deployment["spec"]["strategy"]["type"] == "Recreate"
        pod = deployment["spec"]["template"]
        container = pod["spec"]["containers"][0]
        env = resolved_env(container)
        mount = next(m for m in container["volumeMounts"] if env["INUS_INGEST_ASSETS_FILE"].startswith(m["mountPath"]))
        volume = next(v for v in pod["spec"]["volumes"] if v["name"] == mount["name"])
        root = tmp_path / deployment["metadata"]["name"]
        for source in volume["projected"]["sources"]:
            data = config_values()[source["configMap"]["name"]]
            for item in source["configMap"]["items"]:
                (root / item["path"]).parent.mkdir(parents=True, exist_ok=True)
                (root / item["path"]).write_text(data[item["key"]], encoding="utf-8")
        loaded = load_assets(root / Path(env["INUS_INGEST_ASSETS_FILE"]).relative_to(mount["mountPath"]))
        served += [asset.name for asset in loaded.config.assets]
    assert len(served) == len(set(served)), "an asset is served by one ingest group only"
    for name, text in config_values()["inus-calibration"].items():
        assert CalibrationFile.model_validate(json.loads(text)).camera == name.removesuffix(".json").replace("-", "/")


def test_mongo_replica_set_members_match_the_statefulset_and_the_uri() -> None:
    sts = one("StatefulSet", "mongo")
    script = " ".join(one("Job", "mongo-rs-initiate")["spec"]["template"]["spec"]["containers"][0]["command"])
    service = sts["spec"]["serviceName"]
    members = [f"mongo-{i}.{service}:27017" for i in range(sts["spec"]["replicas"])]
    assert re.findall(r'host: "([^"]+)"', script) == members
    assert config_values()["inus-platform"]["MONGO_HOSTS"].split(",") == members
    replica_set = config_values()["inus-platform"]["MONGO_REPLICA_SET"]
    args = sts["spec"]["template"]["spec"]["containers"][0]["args"]
    assert args[args.index("--replSet") + 1] == replica_set and f'_id: "{replica_set}"' in script
    backend = one("StatefulSet", "backend")["spec"]["template"]["spec"]["containers"][0]
    uri = resolved_env(backend)["MONGO_URI"]
    assert uri == f"mongodb://admin:{STRONG}@{','.join(members)}/?replicaSet={replica_set}&authSource=admin"
    keyfile = args[args.index("--keyFile") + 1]
    init = sts["spec"]["template"]["spec"]["initContainers"][0]
    assert f"chmod 0400 {keyfile}" in init["command"][-1]


def test_emqx_nodes_discover_each_other_through_the_headless_service() -> None:
    sts = one("StatefulSet", "emqx")
    container = sts["spec"]["template"]["spec"]["containers"][0]
    env = resolved_env(container)
    headless = sts["spec"]["serviceName"]
    assert env["EMQX_CLUSTER__DNS__NAME"] == f"{headless}.inus.svc.cluster.local"
    assert env["EMQX_NODE__NAME"] == f"emqx@pod-0.{headless}.inus.svc.cluster.local"
    conf = config_values()["inus-emqx-config"]["emqx.conf"]
    assert "discovery_strategy = dns" in conf and "record_type = srv" in conf
    mounts = {m["mountPath"] for m in container["volumeMounts"]}
    for path in re.findall(r'"(/opt/emqx/etc/inus/[^"]+)"', conf):
        assert str(Path(path).parent) in mounts, path
    assert {"users.csv", "acl.conf"} <= secret_keys()["inus-emqx-auth"]
    assert {"tls.crt", "tls.key"} <= secret_keys()["inus-broker-tls"]
    assert resolved_env(one("Deployment", "detection")["spec"]["template"]["spec"]["containers"][0])["MQTT_URL"] == (
        "mqtt://broker:1883"
    )
    assert one("Service", "broker")["spec"]["ports"][0]["port"] == 1883


def test_workers_drop_their_session_and_record_keepers_resume_it() -> None:
    """Deployments get random pod names: a persistent session would keep a gone pod's share of the group."""
    for workload, pod in pod_specs():
        for container in containers(pod, init=False):
            env = resolved_env(container)
            if python_module(container) in ("services.detection", "services.localization"):
                assert workload["kind"] == "Deployment" and env["INUS_MQTT_SESSION_EXPIRY_S"] == "0"
            if python_module(container) == "services.backend":
                assert workload["kind"] == "StatefulSet" and int(env["INUS_MQTT_SESSION_EXPIRY_S"]) > 0


def test_the_cot_bridge_is_one_replica_per_tak_endpoint_logged_in_as_a_bridge(monkeypatch: pytest.MonkeyPatch) -> None:
    deployment = one("Deployment", "events")
    assert deployment["spec"]["replicas"] == 1 and deployment["spec"]["strategy"]["type"] == "Recreate"
    container = deployment["spec"]["template"]["spec"]["containers"][0]
    env = resolved_env(container)
    assert env["INUS_MQTT_USERNAME"] in AccountSettings().bridge_users
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    assert EventsSettings().tak_url == config_values()["inus-platform"]["TAK_URL"]
    assert not container.get("ports"), "the bridge sends to TAK and accepts no connections"
