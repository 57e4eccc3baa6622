"""A real service under the local stack killed with SIGKILL: the stack restarts it within 5 s, and its retained
availability goes offline (the broker's last will) and back online."""

from __future__ import annotations

import os
import queue
import re
import signal
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import paho.mqtt.client as mqtt
import pytest
from paho.mqtt.enums import CallbackAPIVersion

from shared.contracts import topics
from shared.contracts.assets import Availability, ServiceAvailability
from tests.fixtures.mosquitto import DevBroker
from tests.integration.test_stack import StackRun, _config, _env

pytestmark = [pytest.mark.slow, pytest.mark.broker, pytest.mark.mongo, pytest.mark.timeout(90)]

RESTART_LIMIT_S = 5.0
ONLINE_LIMIT_S = 20.0


@pytest.fixture
def stacks() -> Iterator[list[StackRun]]:
    runs: list[StackRun] = []
    yield runs
    for run in runs:
        run.kill()


def next_state(states: queue.Queue[tuple[float, ServiceAvailability]], timeout_s: float) -> tuple[float, Availability]:
    at, message = states.get(timeout=timeout_s)
    return at, message.state


def test_a_killed_service_is_restarted_and_its_availability_flips(
    tmp_path: Path, mqtt_dev_broker: DevBroker, mongo_uri: str, stacks: list[StackRun]
) -> None:
    instance = f"kill{uuid.uuid4().hex[:6]}"
    states: queue.Queue[tuple[float, ServiceAvailability]] = queue.Queue()
    watcher = mqtt.Client(callback_api_version=CallbackAPIVersion.VERSION2, protocol=mqtt.MQTTv5)
    watcher.on_message = lambda _c, _u, m: states.put(
        (time.monotonic(), ServiceAvailability.from_json(bytes(m.payload)))
    )
    watcher.connect(mqtt_dev_broker.host, mqtt_dev_broker.port)
    watcher.subscribe(topics.service_availability("tracking", instance), qos=1)
    watcher.loop_start()
    child: dict[str, object] = {"name": "tracking", "module": "services.tracking", "availability": "tracking"}
    children = [child]
    env = _env(MQTT_URL=mqtt_dev_broker.url, MONGO_URI=mongo_uri, INUS_TRACKING_INSTANCE=instance)
    try:
        stack = StackRun(_config(tmp_path, children), env)
        stacks.append(stack)
        pid = int(stack.expect(r"started tracking \(pid (\d+)\)").group(1))
        assert next_state(states, ONLINE_LIMIT_S)[1] is Availability.ONLINE
        stack.expect(r"tracking healthy", timeout_s=ONLINE_LIMIT_S)
        mark = stack.mark()
        killed_at = time.monotonic()
        os.kill(pid, signal.SIGKILL)
        again = stack.expect(r"restarted tracking \(pid (\d+), restart 1\)", timeout_s=RESTART_LIMIT_S, since=mark)
        restart_s = time.monotonic() - killed_at
        assert restart_s < RESTART_LIMIT_S and int(again.group(1)) != pid
        offline_at, state = next_state(states, RESTART_LIMIT_S)
        assert state is Availability.OFFLINE, "the broker's last will did not say offline"
        online_at, state = next_state(states, ONLINE_LIMIT_S)
        assert state is Availability.ONLINE and online_at > offline_at
        print(
            f"restart {restart_s:.2f} s, offline after {offline_at - killed_at:.2f} s, "
            f"online again after {online_at - killed_at:.2f} s"
        )
        assert any(re.search(r"tracking exited with signal SIGKILL", line) for line in stack.lines)
        assert stack.stop(signal.SIGTERM, 15) == 0
    finally:
        watcher.disconnect()
        watcher.loop_stop()
