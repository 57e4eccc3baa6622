"""The back end against hostile clients, on the real broker and MongoDB-protocol server: login back-off that
slows an attacker and never locks the owner out, request bodies nested beyond the limit on every route, and
commands on the bus that did not come through the back end."""

from __future__ import annotations

import io
import logging
import re
import typing
import uuid
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlencode

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymongo import MongoClient

from bench.support.polling import wait_until
from services.backend.app import MAX_BODY_BYTES, route_specs
from services.backend.config import BackendSettings
from services.backend.http.routing import RouteSpec
from services.backend.security.depth import MAX_DEPTH
from services.backend.service import Backend
from shared.bus import Bus, BusSettings
from shared.contracts import topics
from shared.contracts.base import new_id
from shared.contracts.commands import ZoomCommand
from shared.contracts.examples import COMMAND_EXAMPLES, EXAMPLES
from shared.contracts.topics import CommandKind, TopicKind
from tests.fixtures.mosquitto import SecuredBroker, start_dev_broker

ADMIN_PASSWORD = "abuse-admin-password-61"
OWNER_PASSWORD = "tangerine-orbit-password-5"
BACKOFF_S = 30.0
"""Long enough that no wait can run out while a test runs, however loaded the machine."""
PER_PAIR = 3
PER_ADDRESS = 8
ATTACKER, OWNER, OFFICE = "203.0.113.66", "198.51.100.7", "192.0.2.20"
LOGIN = "/api/v1/auth/login"


@dataclass
class Env:
    """A running back end, its Flask test client and an admin token."""

    backend: Backend
    client: Any  # the Flask test client; its responses' .json is untyped
    admin: str

    def login(self, username: str, password: str, address: str) -> Any:
        body = {"username": username, "password": password}
        return self.client.post(LOGIN, json=body, environ_base={"REMOTE_ADDR": address})


@pytest.fixture(scope="module")
def env(mqtt_broker: SecuredBroker, mongo_uri: str) -> Iterator[Env]:
    db_name = f"abuse_{uuid.uuid4().hex[:12]}"
    creds = mqtt_broker.backend
    settings = BackendSettings(
        mongo_uri=mongo_uri,
        database=db_name,
        admin_password=ADMIN_PASSWORD,
        server="werkzeug",
        instance=f"abuse-{uuid.uuid4().hex[:6]}",
        token_cache_s=0,
        login_max_failures=PER_PAIR,
        login_max_failures_per_ip=PER_ADDRESS,
        login_backoff_s=BACKOFF_S,
    )
    bus = BusSettings(url=mqtt_broker.url, username=creds.username, password=creds.password, session_expiry_s=0)
    backend = Backend(settings, bus).start()
    try:
        assert backend.bus.wait_connected(10), backend.bus.last_error
        client: Any = backend.app.test_client()
        first = client.post(LOGIN, json={"username": "admin", "password": ADMIN_PASSWORD})
        assert first.status_code == 200, first.json
        admin = first.json["token"]
        made = client.post(
            "/api/v1/users",
            json={"username": "owner", "role": "officer", "password": OWNER_PASSWORD},
            headers={"Authorization": f"Bearer {admin}"},
        )
        assert made.status_code == 201, made.json
        yield Env(backend, client, admin)
    finally:
        backend.stop()
        mongo: MongoClient[dict[str, Any]]
        with MongoClient(mongo_uri) as mongo:
            mongo.drop_database(db_name)


def _rate_limited(response: Any) -> int:
    assert response.status_code == 429, response.json
    assert response.json["error"]["code"] == "rate_limited"
    wait = int(response.headers["Retry-After"])
    assert 1 <= wait <= BACKOFF_S
    return wait


def test_the_owner_logs_in_while_an_attacker_hammers_the_account(env: Env) -> None:
    guesses = [env.login("owner", f"guess-number-{i}", ATTACKER).status_code for i in range(PER_PAIR)]
    assert guesses == [401] * PER_PAIR
    for i in range(10):
        _rate_limited(env.login("owner", f"guess-after-{i}", ATTACKER))
    _rate_limited(env.login("owner", OWNER_PASSWORD, ATTACKER))  # waiting: even the right password tells nothing
    assert env.login("owner", OWNER_PASSWORD, OWNER).status_code == 200
    assert env.login("owner", "owner-typo-password", OWNER).status_code == 401
    assert env.login("owner", OWNER_PASSWORD, OWNER).status_code == 200  # its own typo cleared by the success
    _rate_limited(env.login("owner", "one-more-guess-xx", ATTACKER))
    me = env.client.get(
        "/api/v1/auth/me",
        headers={"Authorization": f"Bearer {env.login('owner', OWNER_PASSWORD, OWNER).json['token']}"},
    )
    assert me.status_code == 200 and me.json["username"] == "owner"


def test_successful_logins_never_count_and_a_guessing_address_waits(env: Env) -> None:
    logins = [env.login("owner", OWNER_PASSWORD, OFFICE).status_code for _ in range(PER_ADDRESS + PER_PAIR + 2)]
    assert logins == [200] * len(logins)  # a C2 client logging in again and again is never limited
    scanner = "203.0.113.99"
    names = [f"user{i}" for i in range(PER_ADDRESS)]
    assert [env.login(name, "not-the-password-1", scanner).status_code for name in names] == [401] * PER_ADDRESS
    _rate_limited(env.login("someone-else", "not-the-password-1", scanner))
    _rate_limited(env.login("owner", OWNER_PASSWORD, scanner))
    assert env.login("owner", OWNER_PASSWORD, OFFICE).status_code == 200


# --- request bodies nested beyond the limit ---------------------------------------------------------------

KML_NS = b'<kml xmlns="http://www.opengis.net/kml/2.2">'


def _arrays(depth: int) -> bytes:
    return b"[" * depth + b"]" * depth


def _objects(depth: int) -> bytes:
    return b'{"a":' * depth + b"1" + b"}" * depth


def _geometry(depth: int) -> bytes:
    """A plausible zone or GeoJSON document whose coordinates nest ``depth`` levels in all."""
    inner = _arrays(depth - 2)
    return b'{"name":"deep","geometry":{"type":"Polygon","coordinates":' + inner + b"}}"


def _kml(depth: int) -> bytes:
    return KML_NS + b"<Folder>" * (depth - 1) + b"</Folder>" * (depth - 1) + b"</kml>"


def _kmz(depth: int) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("doc.kml", _kml(depth))
    return out.getvalue()


JSON_BODIES = {
    "100,000 nested arrays": _arrays(100_000),
    "50,000 nested objects": _objects(50_000),
    "a geometry one level too deep": _geometry(MAX_DEPTH + 1),
}
XML_BODIES = {"100,000 nested elements": _kml(100_000), "one level too deep": _kml(MAX_DEPTH + 1)}
UPLOADS = {
    "application/json": JSON_BODIES,
    "application/geo+json": JSON_BODIES,
    "application/vnd.google-earth.kml+xml": XML_BODIES,
    "application/vnd.google-earth.kmz": {
        name: _kmz(d) for name, d in (("100,000", 100_000), ("limit+1", MAX_DEPTH + 1))
    },
    "application/octet-stream": {**{k: v for k, v in JSON_BODIES.items() if v[:1] == b"{"}, **XML_BODIES},
}
"""Deep documents of each media type a route may take as its raw body (a file import); an octet stream is
sniffed, so it gets the documents that look like GeoJSON or KML."""


def _url(spec: RouteSpec) -> str:
    url = re.sub(r"<int:[^>]+>", "1", spec.rule)
    url = re.sub(r"<(?:[a-z]+:)?[A-Za-z_]+>", "no-such-thing", url)
    if spec.query is None:
        return url
    required: dict[str, str] = {}
    for name, info in spec.query.model_fields.items():
        if info.is_required():
            choices = typing.get_args(info.annotation)
            assert typing.get_origin(info.annotation) is typing.Literal, f"{spec.rule}: give a value for {name}"
            required[name] = str(choices[0])
    return f"{url}?{urlencode(required)}" if required else url


def _deep_refused(response: Any, where: str) -> None:
    assert response.status_code == 400, f"{where}: {response.status_code} {response.get_data(as_text=True)[:300]}"
    error = response.json["error"]
    assert error["code"] in ("invalid_json", "invalid_overlay"), where
    assert f"deeper than {MAX_DEPTH} levels" in error["message"], (where, error)


def _cases() -> list[tuple[RouteSpec, str, bytes]]:
    cases = []
    for spec in route_specs():
        if spec.body is not None:
            cases += [(spec, "application/json", body) for body in JSON_BODIES.values()]
        for media in spec.upload:
            if media in UPLOADS:
                cases += [(spec, media, body) for body in UPLOADS[media].values()]
            else:  # a format that cannot nest (an SDP offer...); a JSON or XML one must get deep documents above
                assert not re.search(r"json|xml|zip|kmz", media), f"{spec.rule}: no deep document for {media}; add one"
    return cases


def test_every_route_that_takes_a_body_refuses_one_nested_too_deep(env: Env) -> None:
    cases = _cases()
    routes = {(spec.method, spec.rule) for spec, _, _ in cases}
    assert len(routes) >= 10, routes
    for spec, media, body in cases:
        response = env.client.open(
            _url(spec),
            method=spec.method,
            data=body,
            content_type=media,
            headers={"Authorization": f"Bearer {env.admin}"},
        )
        _deep_refused(response, f"{spec.method} {spec.rule} ({media}, {len(body)} bytes)")


def test_every_json_body_over_the_size_limit_is_a_clean_413(env: Env) -> None:
    big = b'{"name":"' + b"x" * MAX_BODY_BYTES + b'"}'
    for spec in route_specs():
        if spec.body is None:
            continue
        response = env.client.open(
            _url(spec),
            method=spec.method,
            data=big,
            content_type="application/json",
            headers={"Authorization": f"Bearer {env.admin}"},
        )
        assert response.status_code == 413, (spec.rule, response.status_code)
        assert response.json["error"]["code"] == "payload_too_large", spec.rule


def test_a_body_at_the_limit_is_parsed(env: Env) -> None:
    zone = env.client.post(
        "/api/v1/zones",
        data=_geometry(MAX_DEPTH),
        content_type="application/json",
        headers={"Authorization": f"Bearer {env.admin}"},
    )
    assert zone.status_code == 400 and zone.json["error"]["code"] == "invalid_request", (
        zone.json
    )  # parsed, then invalid


def test_routes_without_a_body_ignore_a_deep_one(env: Env) -> None:
    for spec in route_specs():
        if spec.method == "GET" or spec.body is not None or spec.upload:
            continue
        token = env.login("admin", ADMIN_PASSWORD, OFFICE).json["token"]  # logout ends the token it came with
        response = env.client.open(
            _url(spec),
            method=spec.method,
            data=_arrays(100_000),
            content_type="application/json",
            headers={"Authorization": f"Bearer {token}"},
        )
        answer = response.get_json(silent=True) or {}
        assert response.status_code != 500, f"{spec.method} {spec.rule}: {answer}"  # a proxied route may say 502


CLOSERS = {b"[": b"]", b'{"k":': b"}", b'[1,{"k":[': b"]}]", b'{"a":1,"b":': b"}"}
NESTING = st.lists(st.sampled_from(sorted(CLOSERS)), min_size=MAX_DEPTH + 1, max_size=5 * MAX_DEPTH)


@settings(max_examples=20, deadline=None, database=None, suppress_health_check=list(HealthCheck))
@given(openers=NESTING, route=st.sampled_from([s for s in route_specs() if s.body is not None]))
def test_fuzzed_deep_nesting_is_a_clean_400(env: Env, openers: list[bytes], route: RouteSpec) -> None:
    body = b"".join(openers) + b"0" + b"".join(CLOSERS[o] for o in reversed(openers))
    response = env.client.open(
        _url(route),
        method=route.method,
        data=body,
        content_type="application/json",
        headers={"Authorization": f"Bearer {env.admin}"},
    )
    _deep_refused(response, f"{route.method} {route.rule}")


# --- commands that bypass the audit trail ------------------------------------------------------------------


def test_a_command_the_backend_did_not_send_is_counted_and_logged(
    mongo_uri: str, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    """On the development broker anyone may publish a command; the back end sees each one the audit lacks."""
    broker = start_dev_broker(tmp_path)  # of its own: no other module's offline member in the "backend" group
    db_name = f"watch_{uuid.uuid4().hex[:12]}"
    settings = BackendSettings(
        mongo_uri=mongo_uri, database=db_name, admin_password=ADMIN_PASSWORD, server="werkzeug", token_cache_s=0
    )
    backend = Backend(settings, BusSettings(url=broker.url, session_expiry_s=0))
    forger = Bus(BusSettings(url=broker.url), service="mallory", instance="x", persistent=False)
    zoom = COMMAND_EXAMPLES[CommandKind.ZOOM]
    assert isinstance(zoom, ZoomCommand)
    status = EXAMPLES[TopicKind.ASSET_STATUS].model_copy(update={"asset": zoom.asset, "id": new_id()})
    try:
        backend.start()
        forger.start()
        assert backend.bus.wait_connected(10) and forger.wait_connected(10), backend.bus.last_error
        client: Any = backend.app.test_client()
        forger.publish(topics.asset_status(zoom.asset), status).wait_for_publish(5)
        token = client.post(LOGIN, json={"username": "admin", "password": ADMIN_PASSWORD}).json["token"]
        auth = {"Authorization": f"Bearer {token}"}
        assert wait_until(lambda: client.get(f"/api/v1/assets/{zoom.asset}", headers=auth).status_code == 200)
        sent = client.post(
            "/api/v1/commands/zoom", json={"asset": zoom.asset, "camera": zoom.camera, "zoom": 3}, headers=auth
        )
        assert sent.status_code == 202, sent.json
        forged = zoom.model_copy(update={"id": new_id(), "issued_by": "mallory", "zoom": 8.0})
        with caplog.at_level(logging.WARNING, logger="services.backend.command_watch"):
            forger.publish(topics.command(zoom.asset, zoom.camera, CommandKind.ZOOM), forged).wait_for_publish(5)

            def counted() -> bool:
                text = client.get("/metrics").get_data(as_text=True)
                audited = 'inus_backend_bus_commands_total{audited="yes",kind="zoom"} 1.0' in text
                return audited and 'inus_backend_bus_commands_total{audited="no",kind="zoom"} 1.0' in text

            assert wait_until(counted)
        warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
        assert any(forged.id in w and "'mallory'" in w for w in warnings), warnings
        assert sent.json["id"] not in " ".join(warnings)
        audit = client.get("/api/v1/commands", headers=auth).json["items"]
        assert [c["id"] for c in audit] == [sent.json["id"]]  # the forgery is not in the trail, only counted
    finally:
        forger.stop()
        backend.stop()
        broker.server.stop()
        mongo: MongoClient[dict[str, Any]]
        with MongoClient(mongo_uri) as mongo:
            mongo.drop_database(db_name)
