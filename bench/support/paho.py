"""Bare paho-mqtt clients for the baselines, with the socket options and window the bus uses."""

from __future__ import annotations

import socket
import threading
from collections.abc import Callable
from typing import Any

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion
from paho.mqtt.packettypes import PacketTypes
from paho.mqtt.properties import Properties

SIDE = "paho 2, MQTT v5, TCP_NODELAY, clean start"
"""What every baseline client here does, for the benches' JSON."""


def _no_delay(_client: mqtt.Client, _userdata: object, sock: Any) -> None:
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)


def raw_client(
    host: str, port: int, name: str, inflight: int, on_message: Callable[..., None] | None = None
) -> mqtt.Client:
    """A connected, looping client: TCP_NODELAY, ``inflight`` QoS 1 messages each way (Receive Maximum)."""
    client = mqtt.Client(callback_api_version=CallbackAPIVersion.VERSION2, client_id=name, protocol=mqtt.MQTTv5)
    client.max_inflight_messages_set(inflight)
    client.max_queued_messages_set(0)
    client.on_socket_open = _no_delay
    ready = threading.Event()
    client.on_connect = lambda *_a: ready.set()
    if on_message is not None:
        client.on_message = on_message
    props = Properties(PacketTypes.CONNECT)
    props.ReceiveMaximum = inflight
    client.connect(host, port, properties=props)
    client.loop_start()
    if not ready.wait(10):
        raise RuntimeError(f"raw paho client {name} did not connect")
    return client


def close(client: mqtt.Client) -> None:
    """Disconnect and stop the network loop."""
    client.disconnect()
    client.loop_stop()
