"""The local stack (python -m services.stack) with a tiny config of dummy children and real servers."""

from __future__ import annotations

import json
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from services.stack import probe
from shared.contracts import topics
from shared.contracts.assets import Availability, ServiceAvailability
from tests.fixtures.mosquitto import DevBroker, SecuredBroker
from tests.fixtures.mqtt import NOT_AUTHORIZED, Probe, accepted

pytestmark = [pytest.mark.slow, pytest.mark.broker]

ROOT = Path(__file__).resolve().parents[2]

SLEEPER = """
import os, subprocess, sys, time
grandchild = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
print(f"ready pid={os.getpid()} grandchild={grandchild.pid} mqtt={os.environ['MQTT_URL']} "
      f"mongo={os.environ['MONGO_URI']}", flush=True)
time.sleep(600)
"""

ANNOUNCER = """
import os, time
from urllib.parse import urlparse
import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion
from shared.contracts import topics
from shared.contracts.assets import Availability, ServiceAvailability
url = urlparse(os.environ["MQTT_URL"])
client = mqtt.Client(CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5)
client.connect(url.hostname, url.port)
client.loop_start()
message = ServiceAvailability(service="announcer", instance="i1", state=Availability.ONLINE)
info = client.publish(topics.service_availability("announcer", "i1"), message.to_json(), qos=1, retain=True)
info.wait_for_publish(5)
print(f"announced pid={os.getpid()}", flush=True)
time.sleep(600)
"""

STUBBORN = """
import os, signal, time
signal.signal(signal.SIGTERM, signal.SIG_IGN)
print(f"stubborn pid={os.getpid()}", flush=True)
time.sleep(600)
"""


class StackRun:
    """A running ``python -m services.stack`` whose output lines are collected by a thread."""

    def __init__(self, config: Path, env: dict[str, str]) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-m", "services.stack", "--config", str(config)],
            cwd=ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            text=True,
        )
        self.lines: list[str] = []
        self._queue: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self._queue.put(line.rstrip("\n"))

    def mark(self) -> int:
        """Index of the next line to be collected, for :meth:`expect`'s ``since``."""
        return len(self.lines)

    def expect(self, pattern: str, timeout_s: float = 20.0, since: int = 0) -> re.Match[str]:
        """The first line from index ``since`` on matching ``pattern``, waiting for more output if needed."""
        for line in self.lines[since:]:
            match = re.search(pattern, line)
            if match:
                return match
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                line = self._queue.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                raise AssertionError(f"no line matching {pattern!r}; output:\n" + "\n".join(self.lines)) from None
            self.lines.append(line)
            match = re.search(pattern, line)
            if match:
                return match

    def drain(self, timeout_s: float = 5.0) -> None:
        """Collect output until the stack's stdout closes."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and (self.process.poll() is None or not self._queue.empty()):
            try:
                self.lines.append(self._queue.get(timeout=0.05))
            except queue.Empty:
                continue

    def stop(self, sig: signal.Signals, timeout_s: float) -> int:
        """Send ``sig``, wait for the exit status, and collect the rest of the output."""
        self.process.send_signal(sig)
        try:
            returncode = self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.drain(0.5)
            output = "\n".join(self.lines)
            raise AssertionError(f"stack still running {timeout_s} s after {sig.name}:\n{output}") from None
        self.drain()
        return returncode

    def kill(self) -> None:
        """Cleanup after a failed test: SIGTERM (so the stack stops its own children), then SIGKILL."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()


def _gone(pid: int) -> bool:
    """Whether ``pid`` no longer runs (a zombie waiting for its reaper counts as gone)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] in ("Z", "X")


def _wait_gone(pids: list[int], timeout_s: float = 5.0) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        alive = [p for p in pids if not _gone(p)]
        if not alive:
            return []
        time.sleep(0.05)
    return [p for p in pids if not _gone(p)]


def _config(tmp_path: Path, children: list[dict[str, object]], **extra: object) -> Path:
    config = {
        "run_dir": str(tmp_path / "run"),
        "mqtt_port": 0,
        "mongo_port": 0,
        "color": False,
        "grace_s": 1.5,
        "backoff_initial_s": 0.2,
        "health_interval_s": 0.2,
        "availability_grace_s": 5,
        "children": children,
        **extra,
    }
    path = tmp_path / "stack.json"
    path.write_text(json.dumps(config))
    return path


def _env(**overrides: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("MQTT_URL", "MONGO_URI")}
    env.update(overrides)
    return env


@pytest.fixture
def run_stack() -> Iterator[list[StackRun]]:
    """Stacks started by a test; killed if the test left one running."""
    runs: list[StackRun] = []
    yield runs
    for run in runs:
        run.kill()


def test_stack_supervises_restarts_and_shuts_down_cleanly(tmp_path: Path, run_stack: list[StackRun]) -> None:
    children: list[dict[str, object]] = [
        {"name": "sleeper", "command": [sys.executable, "-c", SLEEPER]},
        {"name": "announcer", "command": [sys.executable, "-c", ANNOUNCER], "availability": "announcer"},
        {"name": "stubborn", "command": [sys.executable, "-c", STUBBORN]},
        {"name": "ghost", "module": "services.no_such_service"},
    ]
    stack = StackRun(_config(tmp_path, children), _env())
    run_stack.append(stack)
    broker_pid = int(stack.expect(r"^\[stack\] started broker \(pid (\d+)\)").group(1))
    mongo_pid = int(stack.expect(r"^\[stack\] started mongo \(pid (\d+)\)").group(1))
    ready = stack.expect(r"^\[sleeper\] ready pid=(\d+) grandchild=(\d+) mqtt=(\S+) mongo=(\S+)$")
    first_pid, first_grandchild = int(ready.group(1)), int(ready.group(2))
    assert re.fullmatch(r"mqtt://127\.0\.0\.1:\d+", ready.group(3))
    assert re.fullmatch(r"mongodb://127\.0\.0\.1:\d+", ready.group(4))
    assert any("skipping ghost: services.no_such_service has no __main__ yet" in line for line in stack.lines)
    stack.expect(r"^\[stack\] announcer healthy \(online: i1\)$")
    stubborn_pid = int(stack.expect(r"^\[stubborn\] stubborn pid=(\d+)$").group(1))

    mark = stack.mark()
    killed_at = time.monotonic()
    os.kill(first_pid, signal.SIGKILL)
    again = stack.expect(r"^\[sleeper\] ready pid=(\d+) grandchild=(\d+)", timeout_s=5.0, since=mark)
    assert time.monotonic() - killed_at < 5.0
    second_pid, second_grandchild = int(again.group(1)), int(again.group(2))
    assert second_pid != first_pid
    assert _wait_gone([first_grandchild]) == [], "the crashed child's own child was left running"
    assert any(re.search(r"sleeper exited with signal SIGKILL; restart in 0\.2 s", line) for line in stack.lines)

    assert stack.stop(signal.SIGTERM, 15) == 0
    assert any("stubborn ignored SIGTERM" in line for line in stack.lines)
    assert stack.lines[-1] == "[stack] stack stopped"
    pids = [broker_pid, mongo_pid, second_pid, second_grandchild, stubborn_pid]
    assert _wait_gone(pids) == [], "orphans left after shutdown"


def test_stack_uses_servers_given_by_environment(
    tmp_path: Path, run_stack: list[StackRun], mqtt_dev_broker: DevBroker, mongo_uri: str
) -> None:
    echo = "import os; print('env', os.environ['MQTT_URL'], os.environ['MONGO_URI'], flush=True)"
    children: list[dict[str, object]] = [{"name": "echo", "command": [sys.executable, "-c", echo], "restart": False}]
    stack = StackRun(_config(tmp_path, children), _env(MQTT_URL=mqtt_dev_broker.url, MONGO_URI=mongo_uri))
    run_stack.append(stack)
    line = stack.expect(r"^\[echo\] env (\S+) (\S+)$")
    assert (line.group(1), line.group(2)) == (mqtt_dev_broker.url, mongo_uri)
    stack.expect(r"^\[stack\] WARNING: echo exited with exit code 0; not restarted$")
    assert stack.stop(signal.SIGINT, 10) == 0
    assert not any(re.search(r"started (broker|mongo)", line) for line in stack.lines)


def test_without_mosquitto_the_stack_stops_and_names_the_debian_package(
    tmp_path: Path, run_stack: list[StackRun]
) -> None:
    children: list[dict[str, object]] = [{"name": "never", "command": [sys.executable, "-c", "print('started')"]}]
    missing = str(tmp_path / "no-such-mosquitto")
    stack = StackRun(_config(tmp_path, children, mosquitto=missing), _env(MONGO_URI="mongodb://127.0.0.1:9"))
    run_stack.append(stack)
    assert stack.process.wait(timeout=30) == 1
    stack.drain()
    failure = next((line for line in stack.lines if "could not start" in line), "")
    assert "needs Mosquitto" in failure and "apt-get install mosquitto" in failure and missing in failure, stack.lines
    assert not any("[never] started" in line for line in stack.lines)


def test_probe_reads_the_retained_availability(mqtt_broker: SecuredBroker, monkeypatch: pytest.MonkeyPatch) -> None:
    creds = mqtt_broker.services["usv_fusion"]
    monkeypatch.setenv("MQTT_URL", mqtt_broker.url)
    monkeypatch.setenv("INUS_MQTT_USERNAME", creds.username)
    monkeypatch.setenv("INUS_MQTT_PASSWORD", creds.password)
    monkeypatch.setenv("INUS_USV_FUSION_INSTANCE", "probe-test")
    publisher = Probe("usv_fusion")
    assert publisher.connect(mqtt_broker.host, mqtt_broker.port, creds.username, creds.password).value == 0
    topic = topics.service_availability("usv_fusion", "probe-test")
    try:
        assert probe.main(["usv_fusion", "--timeout", "0.5"]) == 1, "nothing retained yet"
        online = ServiceAvailability(service="usv_fusion", instance="probe-test", state=Availability.ONLINE)
        assert accepted(publisher.publish(topic, online.to_json(), retain=True))
        assert probe.main(["usv_fusion"]) == 0
        offline = online.model_copy(update={"state": Availability.OFFLINE})
        assert accepted(publisher.publish(topic, offline.to_json(), retain=True))
        assert probe.main(["usv_fusion"]) == 1
        assert probe.main(["usv/fusion"]) == 2
    finally:
        publisher.publish(topic, b"", retain=True)
        publisher.close()


def test_a_oneshot_child_runs_to_completion_before_the_others(tmp_path: Path, run_stack: list[StackRun]) -> None:
    write = "import pathlib, sys; pathlib.Path(sys.argv[1]).write_text('ready'); print('prepared')"
    read = "import os, time; print('sees', open(os.environ['INPUT']).read(), flush=True); time.sleep(600)"
    children: list[dict[str, object]] = [
        {"name": "prep", "command": [sys.executable, "-c", write, "{run_dir}/input.txt"], "oneshot": True},
        {"name": "reader", "command": [sys.executable, "-c", read], "env": {"INPUT": "{run_dir}/input.txt"}},
    ]
    stack = StackRun(_config(tmp_path, children), _env())
    run_stack.append(stack)
    stack.expect(r"\[prep\] prepared")
    stack.expect(r"\[reader\] sees ready")
    assert (tmp_path / "run" / "input.txt").read_text() == "ready"
    assert stack.stop(signal.SIGTERM, 15) == 0


def test_a_failing_oneshot_child_stops_the_stack(tmp_path: Path, run_stack: list[StackRun]) -> None:
    children: list[dict[str, object]] = [
        {"name": "prep", "command": [sys.executable, "-c", "raise SystemExit(3)"], "oneshot": True},
        {"name": "never", "command": [sys.executable, "-c", "print('started')"]},
    ]
    stack = StackRun(_config(tmp_path, children), _env())
    run_stack.append(stack)
    assert stack.process.wait(timeout=30) != 0
    stack.drain()
    assert any("prep failed with exit code 3" in line for line in stack.lines)
    assert not any("[never] started" in line for line in stack.lines)


def test_the_embedded_broker_gives_read_only_accounts_a_listener_of_their_own(
    tmp_path: Path, run_stack: list[StackRun]
) -> None:
    children: list[dict[str, object]] = [{"name": "sleeper", "command": [sys.executable, "-c", SLEEPER]}]
    password = "consumer-password-from-the-environment"
    env = _env(INUS_BROKER_PASSWORD_CONSUMER=password)
    stack = StackRun(_config(tmp_path, children, mqtt_consumer_port=0), env)
    run_stack.append(stack)
    line = stack.expect(r"^\[stack\] MQTT consumer: mqtt://127\.0\.0\.1:(\d+)  login: consumer / (.+)$")
    assert line.group(2) == "(password in INUS_BROKER_PASSWORD_CONSUMER)"  # never printed when it was given
    consumers = int(line.group(1))
    bus = int(stack.expect(r"^\[stack\] stack up: MQTT_URL=mqtt://127\.0\.0\.1:(\d+) ").group(1))
    probes = [Probe("anonymous"), Probe("consumer"), Probe("service")]
    try:
        anonymous, consumer, service = probes
        assert anonymous.connect("127.0.0.1", consumers).value == NOT_AUTHORIZED
        assert consumer.connect("127.0.0.1", consumers, "consumer", password).value == 0
        assert service.connect("127.0.0.1", bus).value == 0  # the services' listener stays anonymous
        assert consumer.subscribe(topics.Filters.TELEMETRY) == 1
        assert accepted(service.publish(topics.telemetry("uav1")))
        assert consumer.next_message().topic == topics.telemetry("uav1")
        assert consumer.publish(topics.telemetry("uav1")) == NOT_AUTHORIZED
    finally:
        for p in probes:
            p.close()
    assert stack.stop(signal.SIGTERM, 15) == 0
