"""Health of the stack's children: process liveness plus the retained ``ServiceAvailability`` on the bus."""

from __future__ import annotations

import logging
import os
import threading
import uuid
from dataclasses import dataclass
from urllib.parse import unquote, urlparse

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion
from pydantic import ValidationError

from services.stack.supervisor import Child, Supervisor
from shared.contracts import topics
from shared.contracts.assets import Availability, ServiceAvailability
from shared.contracts.topics import Filters

logger = logging.getLogger(__name__)


class AvailabilityWatcher:
    """Follows every service instance's retained availability on the broker at ``url`` (paho reconnects)."""

    def __init__(
        self,
        host: str,
        port: int,
        *,
        username: str | None = None,
        password: str | None = None,
        tls: bool = False,
        ca_file: str | None = None,
        client_id: str | None = None,
    ) -> None:
        self._host = host
        self._port = port
        self._lock = threading.Lock()
        self._states: dict[tuple[str, str], Availability] = {}
        self._client = mqtt.Client(
            CallbackAPIVersion.VERSION2,
            client_id=client_id or f"inus-health-{os.getpid()}-{uuid.uuid4().hex[:8]}",
            protocol=mqtt.MQTTv311,
        )
        if username:
            self._client.username_pw_set(username, password)
        if tls:
            self._client.tls_set(ca_certs=ca_file)
        self._client.reconnect_delay_set(1, 5)
        self._client.on_connect = self._on_connect
        self._client.on_message = self._on_message

    @classmethod
    def from_url(cls, url: str) -> AvailabilityWatcher:
        """A watcher for ``mqtt://[user:password@]host:port`` (``mqtts://`` for TLS)."""
        parsed = urlparse(url)
        return cls(
            parsed.hostname or "127.0.0.1",
            parsed.port or (8883 if parsed.scheme == "mqtts" else 1883),
            username=unquote(parsed.username) if parsed.username else None,
            password=unquote(parsed.password) if parsed.password else None,
            tls=parsed.scheme == "mqtts",
        )

    def start(self) -> None:
        """Connect in the background."""
        self._client.connect_async(self._host, self._port, keepalive=30)
        self._client.loop_start()

    def stop(self) -> None:
        """Disconnect."""
        self._client.disconnect()
        self._client.loop_stop()

    def _on_connect(
        self, client: mqtt.Client, _userdata: object, _flags: object, reason: object, _props: object
    ) -> None:
        if getattr(reason, "is_failure", False):
            logger.warning("health watcher could not connect to the broker: %s", reason)
            return
        client.subscribe(Filters.SERVICE_AVAILABILITY, qos=1)

    def _on_message(self, _client: mqtt.Client, _userdata: object, message: mqtt.MQTTMessage) -> None:
        try:
            parsed = topics.parse(message.topic)
            payload = ServiceAvailability.from_json(bytes(message.payload))
        except (topics.TopicError, ValidationError, ValueError) as exc:
            logger.warning("ignoring availability message on %s: %s", message.topic, exc)
            return
        if parsed.service is None or parsed.instance is None:
            return
        with self._lock:
            self._states[(parsed.service, parsed.instance)] = payload.state

    def state(self, service: str, instance: str) -> Availability | None:
        """The latest availability of one instance, or None when none was seen."""
        with self._lock:
            return self._states.get((service, instance))

    def online(self, service: str) -> list[str]:
        """Instances of ``service`` whose latest availability says online."""
        with self._lock:
            return sorted(i for (s, i), st in self._states.items() if s == service and st is Availability.ONLINE)


@dataclass(frozen=True, slots=True)
class Health:
    """One child's health at one moment."""

    alive: bool
    restarts: int
    online: list[str] | None
    healthy: bool
    reason: str


class HealthMonitor:
    """Evaluates every child's health at an interval and logs each change."""

    def __init__(
        self, supervisor: Supervisor, watcher: AvailabilityWatcher | None, *, interval_s: float, grace_s: float
    ) -> None:
        self._supervisor = supervisor
        self._watcher = watcher
        self._interval_s = interval_s
        self._grace_s = grace_s
        self._next = 0.0
        self._last: dict[str, Health] = {}

    def evaluate(self, child: Child, now: float) -> Health:
        """Alive, and (when it has an availability name and a watcher) online within the grace time."""
        alive = child.returncode() is None and child.process is not None
        service = child.spec.availability
        if not alive:
            return Health(False, child.restarts, None, False, "not running")
        if service is None or self._watcher is None:
            return Health(True, child.restarts, None, True, "running")
        online = self._watcher.online(service)
        if online:
            return Health(True, child.restarts, online, True, f"online: {', '.join(online)}")
        waited = now - child.started_at
        if waited < self._grace_s:
            return Health(True, child.restarts, online, True, "running, availability not reported yet")
        return Health(True, child.restarts, online, False, f"no online availability after {self._grace_s:.0f} s")

    def tick(self, now: float) -> None:
        """Evaluate when the interval is over; log the children whose health changed."""
        if now < self._next:
            return
        self._next = now + self._interval_s
        for child in list(self._supervisor.children):
            health = self.evaluate(child, now)
            before = self._last.get(child.name)
            if before is None or (before.healthy, before.reason) != (health.healthy, health.reason):
                log = logger.info if health.healthy else logger.warning
                log("%s %s (%s)", child.name, "healthy" if health.healthy else "UNHEALTHY", health.reason)
            self._last[child.name] = health

    def snapshot(self) -> dict[str, Health]:
        """The latest health of every child."""
        return dict(self._last)
