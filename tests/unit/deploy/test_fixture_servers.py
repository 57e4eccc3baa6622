"""The test-server launcher behind the session fixtures: readiness, port races, clear failures."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import pytest

from services.stack.servers import port_open
from tests.fixtures.servers import ServerStartError, distinct_free_ports, start_server


def _listen(ports: Sequence[int]) -> list[str]:
    code = (
        "import socket, time; s = socket.socket(); "
        f"s.bind(('127.0.0.1', {ports[0]})); s.listen(); print('listening', flush=True); time.sleep(60)"
    )
    return [sys.executable, "-c", code]


def test_server_is_returned_once_it_accepts_connections(tmp_path: Path) -> None:
    server = start_server("listener", _listen, lambda ports: port_open("127.0.0.1", ports[0]), tmp_path)
    try:
        assert port_open("127.0.0.1", server.ports[0])
    finally:
        server.stop()
    assert server.process.poll() is not None


def test_a_lost_port_race_is_retried_then_reported(tmp_path: Path) -> None:
    calls: list[Sequence[int]] = []

    def taken(ports: Sequence[int]) -> list[str]:
        calls.append(ports)
        return [sys.executable, "-c", "print('Error: Address already in use'); raise SystemExit(1)"]

    with pytest.raises(ServerStartError, match="Address already in use"):
        start_server("racer", taken, lambda _ports: False, tmp_path, attempts=3)
    assert len(calls) == 3


def test_a_crash_is_reported_at_once_with_its_log(tmp_path: Path) -> None:
    def broken(_ports: Sequence[int]) -> list[str]:
        return [sys.executable, "-c", "print('Error: bad config line 3'); raise SystemExit(3)"]

    with pytest.raises(ServerStartError, match=r"exited with code 3[\s\S]*bad config line 3"):
        start_server("broken", broken, lambda _ports: False, tmp_path)


def test_distinct_free_ports_are_distinct() -> None:
    ports = distinct_free_ports(5)
    assert len(set(ports)) == 5
