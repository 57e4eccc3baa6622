"""The REST API under hostile clients: schemathesis from its own OpenAPI document (no 5xx, every error a 4xx JSON
with a documented code), NoSQL operator injection, oversized pages and path traversal in the static routes."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from pymongo import MongoClient

from services.backend.config import BackendSettings
from services.backend.service import Backend
from shared.bus import BusSettings
from tests.fixtures.mosquitto import DevBroker

pytestmark = [pytest.mark.broker, pytest.mark.mongo]

ADMIN_PASSWORD = "fuzz-admin-password-93"
SECRET = "top secret outside the web root"
ERROR_CODES = {
    "invalid_request",
    "invalid_json",
    "invalid_cursor",
    "invalid_format",
    "invalid_last_event_id",
    "weak_password",
    "unauthorized",
    "invalid_credentials",
    "forbidden",
    "not_found",
    "webui_not_built",
    "method_not_allowed",
    "payload_too_large",
    "unsupported_media_type",
    "user_exists",
    "last_admin",
    "acknowledged",
    "rate_limited",
    "invalid_overlay",
    "video_refused",
}
"""The 4xx codes of docs/api.md."""
for _media in ("application/sdp", "application/trickle-ice-sdpfrag"):  # WHEP signalling: text sent as raw bytes
    schemathesis.serializer.alias(_media, "application/octet-stream")
STREAMING = "/api/v1/stream"
"""The live stream never ends by itself: left out of the generated calls (its errors are checked below)."""
LOGOUT = "/api/v1/auth/logout"
"""Would end the session the run uses."""


@dataclass
class Rest:
    """A running back end, its Flask test client and an admin token."""

    backend: Backend
    client: Any
    token: str
    webui: Path

    def get(self, url: str, **headers: str) -> Any:
        return self.client.get(url, headers={"Authorization": f"Bearer {self.token}", **headers})


@pytest.fixture(scope="module")
def rest(mqtt_dev_broker: DevBroker, mongo_uri: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rest]:
    root = tmp_path_factory.mktemp("webui")
    webui = root / "dist"
    webui.mkdir()
    (webui / "index.html").write_text("<!doctype html><title>INUS</title>")
    (root / "secret.txt").write_text(SECRET)
    db = f"fuzz_{uuid.uuid4().hex[:12]}"
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=db,
        admin_password=ADMIN_PASSWORD,
        server="werkzeug",
        instance=f"fuzz-{uuid.uuid4().hex[:6]}",
        webui_dir=webui,
        token_cache_s=0,
        login_max_failures_per_ip=10_000,
    )
    bus = BusSettings(url=mqtt_dev_broker.url, session_expiry_s=0)
    backend = Backend(settings, bus).start()
    try:
        assert backend.bus.wait_connected(10), backend.bus.last_error
        client = backend.app.test_client()
        login = client.post("/api/v1/auth/login", json={"username": "admin", "password": ADMIN_PASSWORD})
        assert login.status_code == 200, login.json
        body: Any = login.json
        yield Rest(backend, client, body["token"], webui)
    finally:
        backend.stop()
        mongo: MongoClient[dict[str, Any]]
        with MongoClient(mongo_uri) as mongo:
            mongo.drop_database(db)


def check_answer(response: Any, where: str) -> None:
    """No 5xx; every error a JSON body with a documented code (a Flask or a schemathesis response)."""
    flask = hasattr(response, "get_json")
    text = response.get_data(as_text=True) if flask else response.text
    assert response.status_code < 500, f"{where}: {response.status_code} {text[:300]}"
    if response.status_code >= 400:
        body = response.get_json(silent=True) if flask else response.json()
        assert isinstance(body, dict), f"{where}: not JSON: {text[:200]}"
        assert body["error"]["code"] in ERROR_CODES, f"{where}: {body}"
        assert isinstance(body["error"]["message"], str)


GENERATED = settings(max_examples=10, deadline=None, database=None, suppress_health_check=list(HealthCheck))


def test_generated_requests_never_get_a_server_error(rest: Rest) -> None:
    api = schemathesis.openapi.from_wsgi("/api/v1/openapi.json", rest.backend.app)
    operations = [r.ok() for r in api.get_all_operations()]  # type: ignore[union-attr]
    tried = []
    for operation in operations:
        if operation.path in (STREAMING, LOGOUT):
            continue
        tried.append(f"{operation.method.upper()} {operation.path}")

        @GENERATED
        @given(case=operation.as_strategy())
        def call(case: Any) -> None:
            for headers in ({"Authorization": f"Bearer {rest.token}"}, {}):
                check_answer(case.call(headers=headers), f"{case.method} {case.formatted_path}")

        call()
    assert len(tried) >= 25, tried  # every documented route but the two left out


INJECTIONS = [
    "/api/v1/events?asset[$ne]=x",
    "/api/v1/events?asset=%7B%22%24ne%22%3A%22%22%7D",
    "/api/v1/events?$where=sleep(1000)",
    "/api/v1/events?min_score[$gt]=0",
    "/api/v1/events?label[$in][]=person",
    "/api/v1/tracks?state[$regex]=.*",
    "/api/v1/commands?issued_by[$ne]=",
    "/api/v1/obstacles?group[$exists]=true",
    "/api/v1/assets?asset[$gt]=",
    "/api/v1/events?start[$gt]=2020-01-01T00:00:00Z",
]


@pytest.mark.parametrize("url", INJECTIONS)
def test_operator_injection_through_query_parameters_is_refused(rest: Rest, url: str) -> None:
    response = rest.get(url)
    check_answer(response, url)
    assert response.status_code == 400 and response.json["error"]["code"] == "invalid_request"


def test_operators_in_bodies_are_refused(rest: Rest) -> None:
    response = rest.client.post("/api/v1/auth/login", json={"username": {"$ne": ""}, "password": {"$gt": ""}})
    assert response.status_code == 400 and response.json["error"]["code"] == "invalid_request"
    created = rest.client.post(
        "/api/v1/users",
        json={"username": {"$gt": ""}, "role": "viewer", "password": "long-enough-password-1"},
        headers={"Authorization": f"Bearer {rest.token}"},
    )
    assert created.status_code == 400 and created.json["error"]["code"] == "invalid_request"


@pytest.mark.parametrize("limit", ["0", "-1", "1001", "99999999999999999999", "1e9", "NaN", "100;drop"])
def test_oversized_and_malformed_pages_are_refused(rest: Rest, limit: str) -> None:
    response = rest.get(f"/api/v1/events?limit={limit}")
    assert response.status_code == 400 and response.json["error"]["code"] == "invalid_request"


def test_the_largest_page_is_served(rest: Rest) -> None:
    assert rest.get("/api/v1/events?limit=1000").status_code == 200


@pytest.mark.parametrize(
    "path",
    [
        "/../secret.txt",
        "/%2e%2e/secret.txt",
        "/..%2fsecret.txt",
        "/%2e%2e%2fsecret.txt",
        "/assets/../../secret.txt",
        "/..%5csecret.txt",
        "/....//secret.txt",
        "/.%2e/secret.txt",
        "/index.html/../../secret.txt",
        "/%252e%252e/secret.txt",
    ],
)
def test_path_traversal_in_the_static_routes_is_refused(rest: Rest, path: str) -> None:
    response = rest.client.get(path)
    assert SECRET not in response.get_data(as_text=True)
    assert response.status_code in (200, 400, 404)
    if response.status_code == 200:  # an extension-less route falls back to the workstation's index
        assert "<title>INUS</title>" in response.get_data(as_text=True)
    else:
        check_answer(response, path)


def test_the_stream_refuses_bad_requests_with_json(rest: Rest) -> None:
    check_answer(rest.client.get(STREAMING), "stream without a token")
    bad = rest.client.get(STREAMING, headers={"Authorization": f"Bearer {rest.token}", "Last-Event-ID": "$gt"})
    assert bad.status_code == 400
    check_answer(bad, "stream with a bad Last-Event-ID")
