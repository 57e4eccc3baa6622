"""Benchmark the bus library against raw paho-mqtt on the same broker, in the same run.

Prints one JSON object: publish->receive throughput (1 KiB payloads, QoS 1) and one-way latency
p50/p99 for the bus and for raw paho, with their ratios. Both sides use the same socket options
(TCP_NODELAY), the same in-flight window and Receive Maximum, the same payload bytes; a message that
does not arrive counts as lost on either side (``lost``, ``paho_lost``, ``bus_lost``), never as delivered.
``paho_side`` and ``bus_side`` say what each side did. Starts its own Mosquitto on a free port.

The two sides take turns for ``--rounds`` rounds (raw first in even rounds, the bus first in odd ones), so
that a change of load on a shared machine weighs on both: ``throughput_ratio`` is the median of the rounds'
ratios (each in ``round_ratios``), the rates are medians, the latencies pooled. ``*_cpu_us_per_msg`` is the
process's CPU time per message during the burst (publisher and subscriber both live in this process; the
broker does not), which a busy machine stretches far less than wall time; ``cpu_ratio`` is paho's over the bus's.

Run: .venv/bin/python -m bench.bus [--quick] [--rounds N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from bench.support.paho import SIDE, close, raw_client
from bench.support.servers import local_mosquitto
from shared.bus import Bus, BusSettings, Delivery
from shared.contracts import topics
from shared.contracts.examples import EXAMPLES
from shared.contracts.topics import TopicKind

KEYS = (
    "payload_bytes",
    "messages",
    "latency_probes",
    "bus_msgs_per_s",
    "paho_msgs_per_s",
    "throughput_ratio",
    "round_ratios",
    "rounds",
    "bus_cpu_us_per_msg",
    "paho_cpu_us_per_msg",
    "cpu_ratio",
    "bus_p50_ms",
    "bus_p99_ms",
    "paho_p50_ms",
    "paho_p99_ms",
    "added_p99_ms",
    "bus_lost",
    "paho_lost",
    "lost",
    "bus_side",
    "paho_side",
    "quick",
)
"""The keys of the JSON object this bench prints."""
INFLIGHT = 200
TOPIC = topics.detections("bench", "cam")
PROBE_TIMEOUT_S = 5.0
PAHO_SIDE = (
    f"{SIDE}, in-flight window and Receive Maximum 200, QoS 1 publish of pre-encoded bytes; "
    "the subscriber counts each message (paho acknowledges it)"
)
BUS_SIDE = (
    "shared.bus: the publisher serializes and validates each model, the subscriber validates it and "
    "acknowledges it after its handler ran (worker thread); TCP_NODELAY, clean start, Receive Maximum 200"
)


def _message_of_about_1kib() -> Any:
    example: Any = EXAMPLES[TopicKind.DETECTIONS]
    detections = list(example.detections) * 3
    frame = example.frame.model_copy(update={"asset": "bench", "camera": "cam"})
    return example.model_copy(update={"detections": detections, "frame": frame})


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, round(q / 100 * (len(ordered) - 1)))]


@dataclass
class Counter:
    """Arrivals on the subscriber's side: how many, when the last came, and a wake-up at a target count."""

    count: int = 0
    target: int = 0
    last: float = 0.0
    done: threading.Event = field(default_factory=threading.Event)

    def arrived(self) -> None:
        self.count += 1
        self.last = time.perf_counter()
        if self.count >= self.target:
            self.done.set()

    def expect(self, more: int) -> None:
        self.done.clear()
        self.target = self.count + more
        if self.count >= self.target:
            self.done.set()


def _measure(send: Callable[[], object], counter: Counter, messages: int, probes: int) -> dict[str, Any]:
    """Throughput (and CPU time) of a burst of ``messages`` and latency of ``probes`` one at a time; a message
    that never arrives is counted lost, not timed."""
    counter.expect(messages)
    cpu = time.process_time()
    start = time.perf_counter()
    for _ in range(messages):
        send()
    counter.done.wait(30 + messages / 500)
    cpu = time.process_time() - cpu
    elapsed = counter.last - start if counter.count else float("inf")
    received = counter.count
    latencies: list[float] = []
    for _ in range(probes):
        counter.expect(1)
        sent = time.perf_counter()
        send()
        if counter.done.wait(PROBE_TIMEOUT_S):
            latencies.append((counter.last - sent) * 1000)
    lost = messages + probes - counter.count
    rate, cpu_per_msg = received / elapsed, cpu / messages * 1e6
    return {"msgs_per_s": rate, "cpu_us_per_msg": cpu_per_msg, "latencies": latencies, "lost": lost}


def bench_raw(port: int, payload: bytes, messages: int, probes: int) -> dict[str, Any]:
    """Throughput and latency with bare paho clients."""
    counter = Counter()
    sub = raw_client("127.0.0.1", port, "raw-sub", INFLIGHT, lambda *_a: counter.arrived())
    subscribed = threading.Event()
    sub.on_subscribe = lambda *_a: subscribed.set()
    sub.subscribe(TOPIC, qos=1)
    if not subscribed.wait(5):
        raise RuntimeError("raw paho subscriber got no SUBACK")
    pub = raw_client("127.0.0.1", port, "raw-pub", INFLIGHT)
    try:
        return _measure(lambda: pub.publish(TOPIC, payload, qos=1), counter, messages, probes)
    finally:
        close(pub)
        close(sub)


def bench_bus(port: int, message: Any, messages: int, probes: int) -> dict[str, Any]:
    """Throughput and latency through the bus library (validated models on both ends)."""
    settings = BusSettings(url=f"mqtt://127.0.0.1:{port}", receive_maximum=INFLIGHT, tcp_nodelay=True)
    counter = Counter()

    def handler(_d: Delivery) -> None:
        counter.arrived()

    sub = Bus(settings, service="bench", instance="sub", persistent=False)
    sub.subscribe(TOPIC, handler)
    sub.start()
    pub = Bus(settings, service="bench", instance="pub", persistent=False).start()
    if not (sub.wait_connected(10) and pub.wait_connected(10)):
        raise RuntimeError("bus clients did not connect")
    time.sleep(0.2)  # let the SUBACK land before timing
    try:
        return _measure(lambda: pub.publish(TOPIC, message), counter, messages, probes)
    finally:
        pub.stop()
        sub.stop()


def _rounds(port: int, message: Any, messages: int, probes: int, rounds: int) -> list[dict[str, dict[str, Any]]]:
    """Each round's figures for both sides, the sides taking turns at going first."""
    payload = message.to_json()
    sides: dict[str, Callable[[], dict[str, Any]]] = {
        "paho": lambda: bench_raw(port, payload, messages, probes),
        "bus": lambda: bench_bus(port, message, messages, probes),
    }
    out = []
    for n in range(rounds):
        order = ("paho", "bus") if n % 2 == 0 else ("bus", "paho")
        out.append({side: sides[side]() for side in order})
    return out


def _side(results: list[dict[str, dict[str, Any]]], side: str) -> dict[str, float]:
    """One side's figures over the rounds: median rate and CPU per message, pooled latencies, losses summed."""
    latencies = [ms for r in results for ms in r[side]["latencies"]]
    return {
        "msgs_per_s": statistics.median(r[side]["msgs_per_s"] for r in results),
        "cpu_us_per_msg": statistics.median(r[side]["cpu_us_per_msg"] for r in results),
        "p50_ms": statistics.median(latencies) if latencies else float("nan"),
        "p99_ms": _percentile(latencies, 99) if latencies else float("nan"),
        "lost": sum(r[side]["lost"] for r in results),
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run both benchmarks on one broker, in turns, and print the JSON summary."""
    parser = argparse.ArgumentParser(prog="python -m bench.bus", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2,000 messages and 100 probes (for the test suite)")
    parser.add_argument("--rounds", type=int, default=None, help="rounds of both sides (default 3; 1 with --quick)")
    args = parser.parse_args(argv)
    messages, probes = (2_000, 100) if args.quick else (20_000, 2_000)
    rounds = args.rounds if args.rounds is not None else (1 if args.quick else 3)
    if rounds < 1:
        parser.error("--rounds must be at least 1")
    message = _message_of_about_1kib()
    with local_mosquitto() as port:
        results = _rounds(port, message, messages, probes, rounds)
    raw, bus = _side(results, "paho"), _side(results, "bus")
    ratios = [r["bus"]["msgs_per_s"] / r["paho"]["msgs_per_s"] for r in results]
    result: dict[str, Any] = {
        "payload_bytes": len(message.to_json()),
        "messages": messages,
        "latency_probes": probes,
        "bus_msgs_per_s": round(bus["msgs_per_s"], 1),
        "paho_msgs_per_s": round(raw["msgs_per_s"], 1),
        "throughput_ratio": round(statistics.median(ratios), 3),
        "round_ratios": [round(r, 3) for r in ratios],
        "rounds": rounds,
        "bus_cpu_us_per_msg": round(bus["cpu_us_per_msg"], 1),
        "paho_cpu_us_per_msg": round(raw["cpu_us_per_msg"], 1),
        "cpu_ratio": round(raw["cpu_us_per_msg"] / bus["cpu_us_per_msg"], 3),
        "bus_p50_ms": round(bus["p50_ms"], 3),
        "bus_p99_ms": round(bus["p99_ms"], 3),
        "paho_p50_ms": round(raw["p50_ms"], 3),
        "paho_p99_ms": round(raw["p99_ms"], 3),
        "added_p99_ms": round(bus["p99_ms"] - raw["p99_ms"], 3),
        "bus_lost": int(bus["lost"]),
        "paho_lost": int(raw["lost"]),
        "lost": int(bus["lost"]),
        "bus_side": BUS_SIDE,
        "paho_side": PAHO_SIDE,
        "quick": args.quick,
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
