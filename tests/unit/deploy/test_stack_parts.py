"""Parts of the local stack without servers: config, backoff, log prefixes, supervision, health evaluation."""

from __future__ import annotations

import io
import sys
import time
from pathlib import Path

import paho.mqtt.client as mqtt
import pytest
from pydantic import ValidationError

from services.stack.config import (
    DEFAULT_SERVICES,
    EVENTS_CHILD,
    SIMULATED_ASSETS,
    ChildConfig,
    StackSettings,
    load_settings,
)
from services.stack.health import AvailabilityWatcher, HealthMonitor
from services.stack.logs import PrefixedPrinter
from services.stack.servers import free_port, pick_port
from services.stack.stack import _redact, missing_main
from services.stack.supervisor import Backoff, ChildSpec, Supervisor, command_line, describe_exit
from shared.contracts import topics
from shared.contracts.assets import Availability, ServiceAvailability


def _no_tak(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("INUS_STACK_TAK_URL", "INUS_EVENTS_TAK_URL"):
        monkeypatch.delenv(name, raising=False)


def test_default_children_are_every_service_and_the_simulated_assets(monkeypatch: pytest.MonkeyPatch) -> None:
    _no_tak(monkeypatch)
    settings = StackSettings(mqtt_url=None, mongo_uri=None)
    assert [c.name for c in settings.children] == ["sim-prepare", *DEFAULT_SERVICES, *SIMULATED_ASSETS]
    assert {"ingest", "detection", "tracking", "localization", "usv_fusion", "backend"} == set(DEFAULT_SERVICES)
    assert settings.children[0].oneshot and not settings.children[1].oneshot
    for child in [settings.children[0], *settings.children[1 + len(DEFAULT_SERVICES) :]]:
        assert child.command is not None and child.command[1:3] == ["-m", "services.sim"]


@pytest.mark.parametrize("variable", ["INUS_STACK_TAK_URL", "INUS_EVENTS_TAK_URL"])
def test_a_tak_url_adds_the_cot_bridge_child(monkeypatch: pytest.MonkeyPatch, variable: str) -> None:
    _no_tak(monkeypatch)
    monkeypatch.setenv(variable, "udp://127.0.0.1:4242")
    settings = StackSettings()
    assert [c.name for c in settings.children][-1] == EVENTS_CHILD
    assert settings.children[-1].env == {"INUS_EVENTS_TAK_URL": "udp://127.0.0.1:4242"}
    assert missing_main("services.events") is None
    given = StackSettings(children=[ChildConfig(name="events", env={"INUS_EVENTS_TAK_URL": "tcp://tak:8087"})])
    assert [c.env for c in given.children] == [{"INUS_EVENTS_TAK_URL": "tcp://tak:8087"}], "a configured one is kept"
    monkeypatch.setenv(variable, "")
    assert EVENTS_CHILD not in [c.name for c in StackSettings().children], "empty: no bridge"
    with pytest.raises(ValidationError, match="tak_url"):
        StackSettings(tak_url="http://tak:8080")


def test_config_file_and_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MQTT_URL", "mqtt://broker.example:1883")
    monkeypatch.delenv("MONGO_URI", raising=False)
    path = tmp_path / "stack.yaml"
    path.write_text("grace_s: 2\nchildren:\n  - name: a\n    command: [sleep, '1']\n")
    settings = load_settings(path)
    assert settings.mqtt_url == "mqtt://broker.example:1883"
    assert settings.mongo_uri is None
    assert settings.grace_s == 2
    assert settings.children == [ChildConfig(name="a", command=["sleep", "1"])]


def test_config_refuses_duplicates_unknown_keys_and_ambiguous_children() -> None:
    with pytest.raises(ValidationError, match="unique"):
        StackSettings(children=[ChildConfig(name="a"), ChildConfig(name="a")])
    with pytest.raises(ValidationError):
        StackSettings(childs=[])  # type: ignore[call-arg]
    with pytest.raises(ValidationError, match="not both"):
        ChildConfig(name="a", module="m", command=["x"])


def test_the_consumers_listener_port_is_its_own(monkeypatch: pytest.MonkeyPatch) -> None:
    assert StackSettings(children=[]).mqtt_consumer_port == 1884
    monkeypatch.setenv("INUS_STACK_MQTT_CONSUMER_PORT", "0")
    assert StackSettings(children=[]).mqtt_consumer_port == 0
    taken = free_port()
    assert pick_port(taken) == taken
    assert pick_port(taken, exclude={taken}) != taken
    assert pick_port(0, exclude={taken}) != taken


def test_backoff_grows_and_is_bounded() -> None:
    backoff = Backoff(initial_s=0.5, maximum_s=4.0)
    assert [backoff.delay(n) for n in range(1, 7)] == [0.5, 1.0, 2.0, 4.0, 4.0, 4.0]


def test_exit_descriptions_and_command_lines() -> None:
    assert describe_exit(3) == "exit code 3"
    assert describe_exit(-9) == "signal SIGKILL"
    assert command_line(["python", "-c", "a\nb"]) == "python -c 'a\\nb'"
    assert command_line(["x" * 500]).endswith("...") and len(command_line(["x" * 500])) == 160


def test_missing_main_is_reported_not_raised() -> None:
    assert missing_main("services.stack") is None
    assert missing_main("services.no_such_thing") == "services.no_such_thing has no __main__ yet"
    assert missing_main("shared") == "shared has no __main__ yet"


def test_redact_hides_passwords() -> None:
    assert _redact("mqtt://detection:s3cret@broker:1883") == "mqtt://detection:***@broker:1883"
    assert _redact("mongodb://127.0.0.1:27017") == "mongodb://127.0.0.1:27017"


def test_prefixed_printer_plain_and_coloured() -> None:
    plain = io.StringIO()
    PrefixedPrinter(plain, color=False).emit("detection", "hello")
    assert plain.getvalue() == "[detection] hello\n"
    coloured = io.StringIO()
    printer = PrefixedPrinter(coloured, color=True)
    printer.emit("detection", "a")
    printer.emit("tracking", "b")
    first, second = coloured.getvalue().splitlines()
    assert first.startswith("\x1b[") and "[detection]\x1b[0m a" in first
    assert first.split("m", 1)[0] != second.split("m", 1)[0], "children get different colours"


def test_supervisor_restarts_a_crashing_child_with_backoff() -> None:
    out = io.StringIO()
    supervisor = Supervisor(PrefixedPrinter(out, color=False), backoff=Backoff(0.05, 0.2), poll_s=0.01)
    spec = ChildSpec("crasher", [sys.executable, "-c", "print('boom'); raise SystemExit(3)"], env={})
    child = supervisor.start(spec)
    deadline = time.monotonic() + 10
    while child.restarts < 2 and time.monotonic() < deadline:
        supervisor.step(time.monotonic())
        time.sleep(0.01)
    supervisor.shutdown()
    assert child.restarts >= 2
    assert child.failures >= 2
    assert out.getvalue().count("[crasher] boom") >= 2


def test_supervisor_does_not_restart_a_child_that_may_finish() -> None:
    supervisor = Supervisor(PrefixedPrinter(io.StringIO(), color=False), backoff=Backoff(0.01, 0.01))
    child = supervisor.start(ChildSpec("once", [sys.executable, "-c", "pass"], env={}, restart=False))
    assert child.process is not None
    child.process.wait(10)
    supervisor.step(time.monotonic())
    supervisor.step(time.monotonic() + 1)
    assert child.finished and child.restarts == 0


class _Watcher:
    def __init__(self, online: list[str]) -> None:
        self._online = online

    def online(self, _service: str) -> list[str]:
        return self._online


def test_health_needs_online_availability_after_the_grace_time() -> None:
    supervisor = Supervisor(PrefixedPrinter(io.StringIO(), color=False))
    child = supervisor.start(
        ChildSpec("svc", [sys.executable, "-c", "import time; time.sleep(30)"], env={}, availability="svc")
    )
    try:
        silent = HealthMonitor(supervisor, _Watcher([]), interval_s=1, grace_s=5)  # type: ignore[arg-type]
        assert silent.evaluate(child, child.started_at + 1).healthy
        late = silent.evaluate(child, child.started_at + 6)
        assert not late.healthy and "no online availability" in late.reason
        online = HealthMonitor(supervisor, _Watcher(["i1"]), interval_s=1, grace_s=5)  # type: ignore[arg-type]
        assert online.evaluate(child, child.started_at + 6).online == ["i1"]
    finally:
        supervisor.shutdown()
    assert not HealthMonitor(supervisor, None, interval_s=1, grace_s=5).evaluate(child, time.monotonic()).alive


def test_watcher_keeps_the_latest_valid_availability() -> None:
    watcher = AvailabilityWatcher("127.0.0.1", 1)

    def deliver(topic: str, payload: bytes) -> None:
        message = mqtt.MQTTMessage(topic=topic.encode())
        message.payload = payload
        watcher._on_message(watcher._client, None, message)

    topic = topics.service_availability("detection", "w1")
    online = ServiceAvailability(service="detection", instance="w1", state=Availability.ONLINE)
    deliver(topic, online.to_json())
    assert watcher.online("detection") == ["w1"]
    deliver(topic, b"{not json")
    assert watcher.state("detection", "w1") is Availability.ONLINE
    offline = ServiceAvailability(service="detection", instance="w1", state=Availability.OFFLINE)
    deliver(topic, offline.to_json())
    assert watcher.online("detection") == []
    assert watcher.state("detection", "w1") is Availability.OFFLINE
