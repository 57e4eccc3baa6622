"""Benchmark the bus library against raw paho-mqtt on the same broker, in the same run.

Prints one JSON object: publish->receive throughput (1 KiB payloads, QoS 1) and one-way latency
p50/p99 for the bus and for raw paho, with their ratios. Starts its own Mosquitto on a free port.
"""

from __future__ import annotations

import json
import statistics
import threading
import time
from collections.abc import Callable

import paho.mqtt.client as mqtt
from paho.mqtt.enums import CallbackAPIVersion

from bench.servers import local_mosquitto
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.examples import EXAMPLES
from shared.contracts.topics import TopicKind

N_THROUGHPUT = 20_000
N_LATENCY = 2_000
INFLIGHT = 200
TOPIC = topics.detections("bench", "cam")


def _message_of_about_1kib() -> object:
    example = EXAMPLES[TopicKind.DETECTIONS]
    detections = list(example.detections) * 3  # type: ignore[attr-defined]
    message = example.model_copy(
        update={
            "detections": detections,
            "frame": example.frame.model_copy(  # type: ignore[attr-defined]
                update={"asset": "bench", "camera": "cam"}
            ),
        }
    )
    return message


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q / 100 * (len(ordered) - 1)))]


def _raw_client(port: int, name: str, on_message: Callable[..., None] | None = None) -> mqtt.Client:
    client = mqtt.Client(callback_api_version=CallbackAPIVersion.VERSION2, client_id=name, protocol=mqtt.MQTTv5)
    client.max_inflight_messages_set(INFLIGHT)
    client.max_queued_messages_set(0)
    ready = threading.Event()
    client.on_connect = lambda *_a: ready.set()
    if on_message is not None:
        client.on_message = on_message
    client.connect("127.0.0.1", port)
    client.loop_start()
    if not ready.wait(10):
        raise RuntimeError("raw paho client did not connect")
    return client


def bench_raw(port: int, payload: bytes) -> dict[str, float]:
    """Throughput and latency with bare paho clients."""
    count = 0
    done = threading.Event()
    arrivals: list[float] = []

    def on_message(_c: object, _u: object, msg: mqtt.MQTTMessage) -> None:
        nonlocal count
        count += 1
        arrivals.append(time.perf_counter())
        if count >= target:
            done.set()

    sub = _raw_client(port, "raw-sub", on_message)
    ok = threading.Event()
    sub.on_subscribe = lambda *_a: ok.set()
    sub.subscribe(TOPIC, qos=1)
    ok.wait(5)
    pub = _raw_client(port, "raw-pub")
    target = N_THROUGHPUT
    start = time.perf_counter()
    for _ in range(N_THROUGHPUT):
        pub.publish(TOPIC, payload, qos=1)
    done.wait(120)
    rate = count / (time.perf_counter() - start)
    latencies = []
    for _ in range(N_LATENCY):
        done.clear()
        target = count + 1
        sent = time.perf_counter()
        pub.publish(TOPIC, payload, qos=1)
        done.wait(5)
        latencies.append((arrivals[-1] - sent) * 1000)
    pub.loop_stop()
    sub.loop_stop()
    return {"msgs_per_s": rate, "p50_ms": statistics.median(latencies), "p99_ms": _percentile(latencies, 99)}


def bench_bus(port: int, message: object) -> dict[str, float]:
    """Throughput and latency through the bus library (validated models on both ends)."""
    settings = BusSettings(url=f"mqtt://127.0.0.1:{port}", receive_maximum=INFLIGHT)
    count = 0
    target = N_THROUGHPUT
    done = threading.Event()
    arrivals: list[float] = []

    def handler(_d: Delivery) -> None:
        nonlocal count
        count += 1
        arrivals.append(time.perf_counter())
        if count >= target:
            done.set()

    sub = Bus(settings, service="bench", instance="sub")
    sub.subscribe(TOPIC, handler)
    sub.start().wait_connected(10)
    pub = Bus(settings, service="bench", instance="pub", persistent=False).start()
    pub.wait_connected(10)
    time.sleep(0.2)  # let the SUBACK land before timing
    start = time.perf_counter()
    for _ in range(N_THROUGHPUT):
        pub.publish(TOPIC, message)  # type: ignore[arg-type]
    done.wait(120)
    rate = count / (time.perf_counter() - start)
    latencies = []
    for _ in range(N_LATENCY):
        done.clear()
        target = count + 1
        sent = time.perf_counter()
        pub.publish(TOPIC, message)  # type: ignore[arg-type]
        done.wait(5)
        latencies.append((arrivals[-1] - sent) * 1000)
    pub.stop()
    sub.stop()
    return {"msgs_per_s": rate, "p50_ms": statistics.median(latencies), "p99_ms": _percentile(latencies, 99)}


def main() -> dict[str, float | int]:
    """Run both benchmarks on one broker and print the JSON summary."""
    message = _message_of_about_1kib()
    payload = message.to_json()  # type: ignore[attr-defined]
    with local_mosquitto() as port:
        raw = bench_raw(port, payload)
        bus = bench_bus(port, message)
    result: dict[str, float | int] = {
        "payload_bytes": len(payload),
        "messages": N_THROUGHPUT,
        "bus_msgs_per_s": round(bus["msgs_per_s"], 1),
        "paho_msgs_per_s": round(raw["msgs_per_s"], 1),
        "throughput_ratio": round(bus["msgs_per_s"] / raw["msgs_per_s"], 3),
        "bus_p50_ms": round(bus["p50_ms"], 3),
        "bus_p99_ms": round(bus["p99_ms"], 3),
        "paho_p50_ms": round(raw["p50_ms"], 3),
        "paho_p99_ms": round(raw["p99_ms"], 3),
        "added_p99_ms": round(bus["p99_ms"] - raw["p99_ms"], 3),
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
