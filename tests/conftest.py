"""Session fixtures with real servers: Mosquitto from broker/'s config and a MongoDB-protocol server.

``mqtt_broker`` (production config: users, ACL, TLS), ``mqtt_dev_broker`` (anonymous dev config),
``mongo_uri`` (MONGO_URI, else nx-27017), ``mongo_client``, and per test ``mongo_db_name`` / ``mongo_db``.
Tests that use them are marked ``broker`` or ``mongo`` automatically.
"""

from __future__ import annotations

import os
import sys
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # tests/ is not an installed package (tests.fixtures)
    sys.path.insert(0, str(ROOT))

from pymongo import MongoClient  # noqa: E402
from pymongo.database import Database  # noqa: E402

from tests.fixtures.mongo import start_nx  # noqa: E402
from tests.fixtures.mosquitto import DevBroker, SecuredBroker, start_dev_broker, start_secured_broker  # noqa: E402

_BROKER_FIXTURES = {"mqtt_broker", "mqtt_dev_broker"}
_MONGO_FIXTURES = {"mongo_uri", "mongo_client", "mongo_db_name", "mongo_db"}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark every test that uses a broker or database fixture, so ``-m "not broker"`` works."""
    for item in items:
        used = set(getattr(item, "fixturenames", ()))
        if used & _BROKER_FIXTURES:
            item.add_marker(pytest.mark.broker)
        if used & _MONGO_FIXTURES:
            item.add_marker(pytest.mark.mongo)


@pytest.fixture(scope="session")
def mqtt_broker(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SecuredBroker]:
    """Mosquitto with broker/mosquitto.conf: no anonymous access, generated users and ACL, TLS listener."""
    broker = start_secured_broker(tmp_path_factory.mktemp("mosquitto"))
    try:
        yield broker
    finally:
        broker.server.stop()


@pytest.fixture(scope="session")
def mqtt_dev_broker(tmp_path_factory: pytest.TempPathFactory) -> Iterator[DevBroker]:
    """Mosquitto with broker/mosquitto.dev.conf: anonymous, no ACL."""
    broker = start_dev_broker(tmp_path_factory.mktemp("mosquitto-dev"))
    try:
        yield broker
    finally:
        broker.server.stop()


@pytest.fixture(scope="session")
def mongo_uri(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """``MONGO_URI`` when set; else a fresh nx-27017 on a free port for the session."""
    external = os.environ.get("MONGO_URI")
    if external:
        yield external
        return
    uri, server = start_nx(tmp_path_factory.mktemp("nx-27017"))
    try:
        yield uri
    finally:
        server.stop()


@pytest.fixture(scope="session")
def mongo_client(mongo_uri: str) -> Iterator[MongoClient[dict[str, object]]]:
    """A pymongo client on the session's server."""
    client: MongoClient[dict[str, object]] = MongoClient(mongo_uri, serverSelectionTimeoutMS=5000)
    try:
        yield client
    finally:
        client.close()


@pytest.fixture
def mongo_db_name(mongo_client: MongoClient[dict[str, object]]) -> Iterator[str]:
    """A database name no other test uses; the database is dropped afterwards."""
    name = f"test_{uuid.uuid4().hex[:16]}"
    yield name
    mongo_client.drop_database(name)


@pytest.fixture
def mongo_db(mongo_client: MongoClient[dict[str, object]], mongo_db_name: str) -> Database[dict[str, object]]:
    """The fresh database of ``mongo_db_name``."""
    return mongo_client[mongo_db_name]
