"""The bus: one MQTT v5 connection with validated publish/subscribe, presence and dead letters."""

from __future__ import annotations

import contextlib
import json
import logging
import re
import socket
import ssl
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion
from paho.mqtt.packettypes import PacketTypes
from paho.mqtt.properties import Properties
from paho.mqtt.subscribeoptions import SubscribeOptions

from shared.bus.acks import Acks
from shared.bus.config import BusSettings
from shared.bus.delivery import Delivery, RejectedMessage, TransientError, decode, route
from shared.bus.lanes import Handlers, Inbound, Lane
from shared.bus.presence import Presence
from shared.bus.unrouted import NO_MATCHING_SUBSCRIBERS, Unrouted
from shared.contracts import topics
from shared.contracts.base import Message
from shared.contracts.commands import AckStatus, CommandAck
from shared.contracts.deadletter import DeadLetter
from shared.contracts.frames import FrameHeader, encode_frame
from shared.contracts.topics import TopicKind
from shared.contracts.usv import LidarScanHeader, encode_scan

logger = logging.getLogger(__name__)

Handler = Callable[[Delivery], None]
Ack = Callable[[], None]
Sink = Callable[[Delivery, Ack], None]
RejectListener = Callable[[str, str], None]
_LOSSY_KINDS = (TopicKind.FRAMES, TopicKind.LIDAR_SCANS)
_CLIENT_ID = re.compile(r"[^A-Za-z0-9_-]")


@dataclass(frozen=True, slots=True)
class _Subscription:
    topic_filter: str
    subscribe_to: str
    handler: Callable[..., None]
    qos: int
    lane: Lane
    deferred: bool = False
    accept: Callable[[str], bool] | None = None


class Bus:
    """A service's connection to the broker.

    - reconnects with bounded backoff and resubscribes by itself;
    - consumers keep a persistent session (``clean_start`` off, session expiry), so what was
      published while they were away is delivered when they return;
    - QoS 1 messages are acknowledged only after their handler returned (a handler raising
      :class:`TransientError` is retried with backoff, unacknowledged, until it succeeds); the worker
      takes up to ``ack_batch`` queued messages at a time and their acknowledgements leave together;
    - a payload that fails validation, or a handler that fails, is logged, counted and republished
      on the service's dead-letter topic with the reason; the service goes on;
    - binary QoS 0 streams (frames, scans) are buffered per subscription and the oldest dropped
      (and counted) when a handler falls behind;
    - every subscription, shared ones included, is made again on every connect, whatever the broker
      says of the session; a QoS 1 message the broker routed to no subscriber soon after a connect
      (a share group not back yet after a broker restart) is sent again for a while (:mod:`shared.bus.unrouted`).
    """

    def __init__(
        self,
        settings: BusSettings,
        *,
        service: str,
        instance: str = "0",
        presence: Presence | None = None,
        persistent: bool = True,
        client_id: str | None = None,
    ) -> None:
        self.settings = settings
        self.service = topics.check_name(service, "service")
        self.instance = topics.check_name(instance, "instance")
        self.presence = presence if presence is not None else Presence.for_service(service, instance)
        self._persistent = persistent
        self._subs: list[_Subscription] = []
        self._route_cache: dict[str, tuple[tuple[Lane, Handlers], ...]] = {}
        self._lock = threading.Lock()
        self._counters: dict[str, int] = {
            "received": 0,
            "handled": 0,
            "rejected": 0,
            "handler_errors": 0,
            "retries": 0,
            "published": 0,
            "oversized": 0,
        }
        self._generation = 0
        self._connected = threading.Event()
        self._live = False
        """Whether this connection has taken its subscriptions (under ``_lock``): a new one is then sent at once."""
        self._subscribed = threading.Event()
        """Set while every subscription sent on this connection has its SUBACK."""
        self._awaiting_suback: set[int] = set()
        self._stopping = threading.Event()
        self._started = False
        self.last_error: str | None = None
        self.on_reject: RejectListener | None = None
        """Called with (topic kind, reason) for every refused message, e.g. to feed metrics."""
        self._client = self._make_client(client_id or _CLIENT_ID.sub("_", f"{service}-{instance}"))
        self._acks = Acks(self._client, lambda: self._generation)
        self._reliable = Lane("reliable", self._work, batch=settings.ack_batch, done=self._acks.flush)
        self._unrouted = Unrouted(self._resend, settings.unrouted_retry_s)

    # --- lifecycle ----------------------------------------------------------------------------

    def _make_client(self, client_id: str) -> mqtt.Client:
        client = mqtt.Client(
            callback_api_version=CallbackAPIVersion.VERSION2,
            client_id=client_id,
            protocol=mqtt.MQTTv5,
            manual_ack=True,
        )
        user, password = self.settings.credentials()
        if user is not None:
            client.username_pw_set(user, password)
        if self.settings.tls:
            client.tls_set(ca_certs=self.settings.ca_file, cert_reqs=ssl.CERT_REQUIRED)
        client.reconnect_delay_set(self.settings.reconnect_min_s, self.settings.reconnect_max_s)
        client.max_queued_messages_set(0)
        client.max_inflight_messages_set(self.settings.receive_maximum)
        if self.presence is not None:
            topic, message = self.presence.offline()
            client.will_set(topic, message.to_json(), qos=1, retain=True)
        if self.settings.tcp_nodelay:
            client.on_socket_open = _no_delay
        client.on_connect = self._on_connect
        client.on_disconnect = self._on_disconnect
        client.on_message = self._on_message
        client.on_publish = self._on_publish
        client.on_subscribe = self._on_subscribe
        return client

    def start(self) -> Bus:
        """Connect in the background; returns at once (see :meth:`wait_connected`)."""
        if self._started:
            return self
        self._started = True
        props = Properties(PacketTypes.CONNECT)
        props.ReceiveMaximum = self.settings.receive_maximum
        props.MaximumPacketSize = self.settings.max_payload_bytes + 64 * 1024
        if self._persistent:
            props.SessionExpiryInterval = self.settings.session_expiry_s
        self._client.connect_async(
            self.settings.host,
            self.settings.port,
            keepalive=self.settings.keepalive_s,
            clean_start=not self._persistent,
            properties=props,
        )
        self._client.loop_start()
        return self

    def wait_connected(self, timeout: float = 10.0) -> bool:
        """Block until connected and every subscription made so far is acknowledged by the broker (SUBACK), or
        until ``timeout``; returns whether both happened (a message published after it reaches this bus)."""
        deadline = time.monotonic() + timeout
        return self._connected.wait(timeout) and self._subscribed.wait(max(0.0, deadline - time.monotonic()))

    @property
    def connected(self) -> bool:
        """Whether the connection is up now."""
        return self._connected.is_set()

    def stop(self, timeout: float = 5.0) -> None:
        """Say offline, disconnect and stop the workers."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        self._unrouted.stop(timeout)
        if self.presence is not None and self.connected:
            topic, message = self.presence.offline()
            info = self._client.publish(topic, message.to_json(), qos=1, retain=True)
            info.wait_for_publish(min(timeout, 2.0))
        self._client.disconnect()
        self._client.loop_stop()
        self._reliable.stop(timeout)
        for sub in self._subs:
            if sub.lane is not self._reliable:
                sub.lane.stop(timeout)
        with self._lock:
            self._live = False
        self._connected.clear()

    def __enter__(self) -> Bus:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # --- publishing ---------------------------------------------------------------------------

    def publish(
        self, topic: str, message: Message, *, qos: int | None = None, retain: bool | None = None
    ) -> mqtt.MQTTMessageInfo:
        """Publish a contract message on a topic of the tree; the model must match the topic."""
        expected, topic_qos, topic_retain = route(topic)
        if not isinstance(message, expected):
            raise TypeError(f"{topic} carries {expected.__name__}, not {type(message).__name__}")
        return self._publish_bytes(
            topic,
            message.to_json(),
            topic_qos if qos is None else qos,
            topic_retain if retain is None else retain,
        )

    def publish_frame(self, header: FrameHeader, image: bytes) -> mqtt.MQTTMessageInfo:
        """Publish an analysis frame (header + encoded image in one binary message, QoS 0)."""
        topic = topics.frames(header.frame.asset, header.frame.camera)
        return self._publish_bytes(topic, encode_frame(header, image), 0, False)

    def publish_scan(self, header: LidarScanHeader, points: np.ndarray) -> mqtt.MQTTMessageInfo:
        """Publish a LiDAR scan (header + float32 points in one binary message, QoS 0)."""
        topic = topics.lidar_scans(header.asset, header.sensor)
        return self._publish_bytes(topic, encode_scan(header, points), 0, False)

    def _publish_bytes(self, topic: str, payload: bytes, qos: int, retain: bool) -> mqtt.MQTTMessageInfo:
        if len(payload) > self.settings.max_payload_bytes:
            raise ValueError(f"payload of {len(payload)} bytes exceeds {self.settings.max_payload_bytes}")
        info = self._client.publish(topic, payload, qos=qos, retain=retain)
        self._count("published")
        return info

    # --- subscribing --------------------------------------------------------------------------

    def subscribe(self, topic_filter: str, handler: Handler, *, share_group: str | None = None) -> None:
        """Call ``handler`` with each validated message on ``topic_filter``.

        With ``share_group``, workers of the same group split the messages (MQTT v5 shared
        subscription). Binary streams (frames, scans) are subscribed with QoS 0 and may be dropped
        when the handler falls behind; everything else with QoS 1, never dropped.
        """
        self._add_subscription(topic_filter, handler, share_group, deferred=False)

    def subscribe_deferred(
        self,
        topic_filter: str,
        sink: Sink,
        *,
        share_group: str | None = None,
        accept: Callable[[str], bool] | None = None,
    ) -> None:
        """Hand each validated message to ``sink(delivery, ack)``; the broker gets its ack when ``ack()`` is called.

        For consumers that finish later on another thread (a batch writer): a message is acknowledged
        only once stored, and redelivered by the broker if the process dies first. With ``accept``, a
        message whose topic it refuses is acknowledged at once, before it is decoded (a partition's
        consumer skipping the other partitions' messages); it must answer the same for the same topic.
        """
        self._add_subscription(topic_filter, sink, share_group, deferred=True, accept=accept)

    def _add_subscription(
        self,
        topic_filter: str,
        handler: Callable[..., None],
        share_group: str | None,
        *,
        deferred: bool,
        accept: Callable[[str], bool] | None = None,
    ) -> None:
        topics.validate_filter(topic_filter)
        lossy = _is_lossy(topic_filter)
        lane = Lane(f"lossy-{len(self._subs)}", self._work, self.settings.frame_buffer) if lossy else self._reliable
        target = topics.shared(share_group, topic_filter) if share_group else topic_filter
        sub = _Subscription(topic_filter, target, handler, 0 if lossy else 1, lane, deferred, accept)
        with self._lock:
            self._subs.append(sub)
            self._route_cache.clear()
            live = self._live  # else the connection's own subscribing, still to come, takes this one too
        if live:
            self._send_subscribe(self._client, [(target, SubscribeOptions(qos=sub.qos, retainHandling=1))])

    def _send_subscribe(self, client: mqtt.Client, requests: list[tuple[str, SubscribeOptions]]) -> None:
        """SUBSCRIBE, and :meth:`wait_connected` waits for its SUBACK (the id is noted before one can arrive)."""
        with self._lock:
            self._subscribed.clear()
            result, mid = client.subscribe(requests)
            if result == mqtt.MQTT_ERR_SUCCESS and mid is not None:
                self._awaiting_suback.add(mid)
            elif not self._awaiting_suback:
                self._subscribed.set()  # not sent (the connection just dropped): the next connect subscribes again

    # --- callbacks (network thread) -----------------------------------------------------------

    def _on_connect(self, client: mqtt.Client, _u: Any, flags: Any, reason: Any, _p: Any) -> None:
        if reason.is_failure:
            self.last_error = f"connection refused: {reason}"
            logger.warning("%s: broker refused the connection: %s", self.service, reason)
            return
        self._generation += 1
        with self._lock:  # one step: a subscription added after it is sent by _add_subscription, one before by us
            subs = list(self._subs)
            self._live = True
            self._awaiting_suback.clear()
            self._subscribed.set()
        if subs:  # also when the session is present: Mosquitto 2.0 does not restore $share ones after a restart
            requests = [(s.subscribe_to, SubscribeOptions(qos=s.qos, retainHandling=1)) for s in subs]
            self._send_subscribe(client, requests)
        self._unrouted.connected()
        if self.presence is not None:
            topic, message = self.presence.online()
            client.publish(topic, message.to_json(), qos=1, retain=True)
        self.last_error = None
        self._connected.set()
        logger.info("%s: connected to %s:%s", self.service, self.settings.host, self.settings.port)

    def _on_subscribe(self, _c: mqtt.Client, _u: Any, mid: int, reasons: list[Any], _p: Any) -> None:
        refused = [str(r) for r in reasons if getattr(r, "is_failure", False)]
        if refused:
            logger.warning("%s: the broker refused a subscription: %s", self.service, ", ".join(refused))
        with self._lock:
            self._awaiting_suback.discard(mid)
            if not self._awaiting_suback:
                self._subscribed.set()

    def _on_disconnect(self, _c: mqtt.Client, _u: Any, _f: Any, reason: Any, _p: Any) -> None:
        with self._lock:
            self._live = False
        self._connected.clear()
        if not self._stopping.is_set():
            self.last_error = f"disconnected: {reason}"
            logger.warning("%s: disconnected (%s); reconnecting", self.service, reason)

    def _on_publish(self, client: mqtt.Client, _u: Any, mid: int, reason: Any, _p: Any) -> None:
        unrouted: tuple[str, bytes] | None = None
        if getattr(reason, "value", None) == NO_MATCHING_SUBSCRIBERS:
            # paho calls this holding the lock of its outgoing messages, where the message still is.
            message = client._out_messages.get(mid)
            if message is not None and message.qos == 1 and not message.retain:
                unrouted = (message.topic, bytes(message.payload))
        self._unrouted.acknowledged(mid, unrouted)

    def _resend(self, topic: str, payload: bytes) -> int:
        return self._client.publish(topic, payload, qos=1).mid

    def _on_message(self, _c: mqtt.Client, _u: Any, msg: mqtt.MQTTMessage) -> None:
        self._count("received")
        topic = msg.topic  # a property that decodes the topic's bytes on every read
        routes = self._routes(topic)
        if not routes:
            self._ack(msg.mid, msg.qos, self._generation)
            return
        payload, received_at = bytes(msg.payload), time.time()
        for lane, handlers in routes:
            lane.put(
                Inbound(topic, payload, msg.qos, msg.mid, bool(msg.retain), self._generation, received_at, handlers)
            )

    def _routes(self, topic: str) -> tuple[tuple[Lane, Handlers], ...]:
        """Each lane that takes ``topic``, with its subscriptions' handlers (memoized until the next subscribe)."""
        found = self._route_cache.get(topic)
        if found is None:
            with self._lock:
                by_lane: dict[int, tuple[Lane, list[tuple[Callable[..., None], bool]]]] = {}
                for s in self._subs:
                    if mqtt.topic_matches_sub(s.topic_filter, topic) and (s.accept is None or s.accept(topic)):
                        by_lane.setdefault(id(s.lane), (s.lane, []))[1].append((s.handler, s.deferred))
                found = tuple((lane, tuple(handlers)) for lane, handlers in by_lane.values())
                if len(self._route_cache) > 10_000:
                    self._route_cache.clear()
                self._route_cache[topic] = found
        return found

    # --- workers ------------------------------------------------------------------------------

    def _work(self, item: Inbound) -> None:
        if len(item.payload) > self.settings.max_payload_bytes:
            self._count("oversized")
            self._reject(item, f"payload of {len(item.payload)} bytes exceeds the size limit")
            return
        try:
            delivery = decode(item.topic, item.payload, item.retained, item.received_at)
        except RejectedMessage as exc:
            self._reject(item, str(exc))
            return
        sinks = sum(deferred for _, deferred in item.handlers)
        ack = self._countdown(item, 1 + sinks) if sinks else None
        for handler, deferred in item.handlers:
            if deferred:
                assert ack is not None
                self._hand_over(handler, delivery, item, ack)
            elif not self._run_handler(handler, delivery, item):
                return  # stopping while retrying: leave it unacknowledged for redelivery
        if ack is not None:
            ack()  # the immediate handlers' share
        else:
            self._count("handled")
            self._hold_ack(item)

    def _hand_over(self, sink: Callable[..., None], delivery: Delivery, item: Inbound, ack: Ack) -> None:
        try:
            sink(delivery, ack)
        except Exception as exc:
            self._count("handler_errors")
            logger.exception("%s: sink failed on %s", self.service, item.topic)
            self._dead_letter(item, f"handler error: {type(exc).__name__}: {exc}")
            ack()

    def _countdown(self, item: Inbound, parts: int) -> Ack:
        """An ack that reaches the broker once all ``parts`` of the message's handling called it."""
        left = [parts]
        lock = threading.Lock()

        def ack() -> None:
            with lock:
                left[0] -= 1
                done = left[0] == 0
            if done:
                self._count("handled")
                self._ack(item.mid, item.qos, item.generation)

        return ack

    def _run_handler(self, handler: Handler, delivery: Delivery, item: Inbound) -> bool:
        delay = 0.05
        while True:
            try:
                handler(delivery)
                return True
            except TransientError as exc:
                self._count("retries")
                logger.warning("%s: %s not handled yet (%s); retrying in %.2fs", self.service, item.topic, exc, delay)
                self._acks.flush()  # what the batch handled before this message is not held up by it
                if self._stopping.wait(delay):
                    return False
                delay = min(delay * 2, 5.0)
            except Exception as exc:
                self._count("handler_errors")
                logger.exception("%s: handler failed on %s", self.service, item.topic)
                self._dead_letter(item, f"handler error: {type(exc).__name__}: {exc}")
                return True

    def _reject(self, item: Inbound, reason: str) -> None:
        self._count("rejected")
        if self.on_reject is not None:
            self.on_reject(_kind_name(item.topic), reason)
        logger.warning("%s: rejected message on %s: %s", self.service, item.topic, reason)
        self._dead_letter(item, reason)
        self._answer_refused_command(item, reason)
        self._hold_ack(item)

    def _answer_refused_command(self, item: Inbound, reason: str) -> None:
        """An operator command that fails validation still gets a rejected acknowledgement, when it has an id."""
        try:
            parsed = topics.parse(item.topic)
            command_id = json.loads(item.payload).get("id")
        except (topics.TopicError, ValueError, AttributeError):
            return
        if parsed.kind is not TopicKind.COMMAND or not isinstance(command_id, str) or not 0 < len(command_id) <= 128:
            return
        assert parsed.asset is not None and parsed.camera is not None and parsed.command is not None
        ack = CommandAck.answer(
            command_id, parsed.command, parsed.asset, parsed.camera, AckStatus.REJECTED, self.service, reason
        )
        self._client.publish(topics.command_ack(parsed.asset, parsed.camera), ack.to_json(), qos=1)

    def _dead_letter(self, item: Inbound, reason: str) -> None:
        if topics.kind_of(item.topic) is TopicKind.DEAD_LETTER:
            return  # never dead-letter a dead letter
        letter = DeadLetter.of(self.service, item.topic, item.payload, reason)
        self._client.publish(topics.dead_letter(self.service), letter.to_json(), qos=1)

    def _ack(self, mid: int, qos: int, generation: int) -> None:
        """Acknowledge now (off the worker lanes: the network thread, a deferred sink's thread)."""
        # An id from an earlier connection means nothing now; the broker redelivers that message.
        if qos > 0 and generation == self._generation:
            self._client.ack(mid, qos)

    def _hold_ack(self, item: Inbound) -> None:
        """Acknowledge a message a worker finished with the rest of its batch (the lane flushes after it)."""
        if item.qos > 0:
            self._acks.add(item.mid, item.generation)

    # --- figures ------------------------------------------------------------------------------

    def _count(self, name: str, n: int = 1) -> None:
        with self._lock:
            self._counters[name] += n

    def stats(self) -> dict[str, int]:
        """Counters since start: received, handled, rejected, dropped, published, resent_unrouted, unrouted..."""
        with self._lock:
            out = dict(self._counters)
            subs = list(self._subs)
        out["dropped"] = sum(s.lane.dropped for s in subs if s.lane is not self._reliable)
        out["resent_unrouted"] = self._unrouted.resent
        out["unrouted"] = self._unrouted.given_up
        out["queued"] = len(self._reliable) + sum(len(s.lane) for s in subs if s.lane is not self._reliable)
        return out


def _kind_name(topic: str) -> str:
    """The topic kind's name, or ``unknown`` for a topic outside the tree."""
    try:
        return topics.parse(topic).kind.value
    except topics.TopicError:
        return "unknown"


def _no_delay(_client: mqtt.Client, _userdata: Any, sock: Any) -> None:
    """Send small MQTT packets at once: Nagle's algorithm plus delayed ACKs add ~40 ms per message otherwise."""
    with contextlib.suppress(OSError, AttributeError):
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)


def _is_lossy(topic_filter: str) -> bool:
    """Whether a filter selects a binary QoS 0 stream (frames or LiDAR scans), judged by its levels."""
    if "#" in topic_filter:
        return False
    try:
        kind = topics.parse(topic_filter.replace("+", "any")).kind
    except topics.TopicError:
        return False
    return kind in _LOSSY_KINDS
