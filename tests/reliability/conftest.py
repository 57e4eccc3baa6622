"""Fixtures of the fault tests: a Mosquitto that can be killed and started again on its port and data."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.reliability.servers import RestartableBroker


@pytest.fixture
def broker(tmp_path: Path) -> Iterator[RestartableBroker]:
    server = RestartableBroker(tmp_path)
    server.start()
    yield server
    server.stop()
