"""Pure HTTP pieces: cursors, formats, OpenAPI paths, query parsing, configuration."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from flask import Flask
from pydantic import ValidationError

from services.backend.__main__ import workstation_line
from services.backend.api.common import parse_box
from services.backend.api.events.models import EventQuery
from services.backend.app import content_security_policy, route_specs
from services.backend.config import DEFAULT_RETENTION_S, BackendSettings
from services.backend.http import cursor, formats
from services.backend.http.errors import ApiError
from services.backend.http.openapi import document, openapi_path
from services.backend.http.routing import parse_query

STRONG_URI = "mongodb://inus:Vq7-rT2p-Lm9x-Kd4s@db:27017/"


def test_cursor_round_trip_and_tamper_checks() -> None:
    query = EventQuery(label=["person"])
    token = cursor.encode("0001abc", query)
    assert cursor.decode(token, query) == "0001abc" and cursor.decode(None, query) is None
    assert cursor.fingerprint(EventQuery(label=["person"], limit=5)) == cursor.fingerprint(query)
    for bad, other in ((token, EventQuery(label=["vessel"])), ("not-base64!!", query), ("eyJrIjoxfQ", query)):
        with pytest.raises(ApiError) as err:
            cursor.decode(bad, other)
        assert err.value.code == "invalid_cursor"


def test_bbox_parsing() -> None:
    assert parse_box("1,2,3,4").max_lat == 4
    for bad in ("1,2,3", "a,b,c,d", "3,2,1,4", "0,-91,1,0"):
        with pytest.raises(ValueError, match="bbox"):
            parse_box(bad)


def test_query_parsing_lists_and_refusals() -> None:
    app = Flask(__name__)
    with app.test_request_context("/?label=person,vessel&label=vehicle&asset=uav1&min_score=0.5"):
        query = parse_query(EventQuery)
        assert isinstance(query, EventQuery)
        assert [v.value for v in query.label or []] == ["person", "vessel", "vehicle"] and query.min_score == 0.5
    for bad in ("/?asset[$ne]=1", "/?min_score=0.1&min_score=0.2", "/?asset=%24where", "/?end=2026-01-01"):
        with app.test_request_context(bad), pytest.raises(ApiError) as err:
            parse_query(EventQuery)
        assert err.value.status == 400


def test_csv_cells_cannot_become_formulas() -> None:
    flat = formats.flatten({"a": {"b": 1, "c": [1, 2]}, "d": "=cmd()"})
    assert flat == {"a.b": 1, "a.c": "[1,2]", "d": "=cmd()"}
    app = Flask(__name__)
    with app.test_request_context("/"):
        body = formats.csv_response(["d"], [flat], "x.csv").get_data()
    assert body.decode().splitlines() == ["d", "'=cmd()"]


def test_openapi_covers_every_route_spec() -> None:
    specs = route_specs()
    doc = document(specs, title="t", version="1")
    assert openapi_path("/api/v1/tracks/<track_id>") == "/api/v1/tracks/{track_id}"
    assert openapi_path("/<path:path>") == "/{path}"
    assert sum(len(ops) for ops in doc["paths"].values()) == len(specs)
    login = doc["paths"]["/api/v1/auth/login"]["post"]
    assert login["security"] == [] and "Retry-After" in login["responses"]["429"]["headers"]
    zoom = doc["paths"]["/api/v1/commands/zoom"]["post"]
    assert zoom["x-required-role"] == "officer" and "requestBody" in zoom
    assert {"202", "400", "404", "503"} <= set(zoom["responses"])
    assert "409" in doc["paths"]["/api/v1/alerts/{alert_id}/ack"]["post"]["responses"]
    health = doc["paths"]["/health"]["get"]["responses"]
    assert health["503"]["content"] == health["200"]["content"]  # the same Health body, degraded
    refs = set(re.findall(r'"#/components/schemas/([^"]+)"', json.dumps(doc)))
    assert refs and refs <= set(doc["components"]["schemas"])


def test_csp_has_no_inline_script_takes_extra_image_sources_and_connects_to_its_own_origin_only() -> None:
    csp = content_security_policy(["https://tiles.example"])
    assert "connect-src 'self';" in csp
    assert "script-src 'self';" in csp and "unsafe-inline" not in csp.split("script-src")[1].split(";")[0]
    assert "img-src 'self' data: blob: https://tiles.example" in csp and "frame-ancestors 'none'" in csp


def test_settings_refuse_unknown_retention_and_weak_production_secrets(tmp_path: Path) -> None:
    partial = BackendSettings(retention_s={"localized": 60})
    assert partial.retention_s["localized"] == 60 and partial.retention_s["tracks"] == DEFAULT_RETENTION_S["tracks"]
    with pytest.raises(ValidationError, match="unknown collections"):
        BackendSettings(retention_s={"nope": 1})
    with pytest.raises(ValidationError, match="ADMIN_PASSWORD"):
        BackendSettings(mode="production")
    with pytest.raises(ValidationError, match="ADMIN_PASSWORD"):
        BackendSettings(mode="production", admin_password="changeme")
    with pytest.raises(ValidationError, match="waitress"):
        BackendSettings(mode="production", admin_password="tangerine-orbit-42", server="werkzeug", mongo_uri=STRONG_URI)
    with pytest.raises(ValidationError, match="MONGO_URI"):
        BackendSettings(mode="production", admin_password="tangerine-orbit-42")
    with pytest.raises(ValidationError):
        BackendSettings(unknown_field=1)  # type: ignore[call-arg]
    assert BackendSettings(mode="production", admin_password="tangerine-orbit-42", mongo_uri=STRONG_URI).production


def test_the_workstation_line_names_the_url_and_how_to_log_in() -> None:
    url = "http://127.0.0.1:8080"
    generated = workstation_line(url, BackendSettings(), "s3cret-once")
    assert generated == "INUS workstation: http://127.0.0.1:8080  login: admin / s3cret-once"
    given = workstation_line(url, BackendSettings(admin_password="from-the-environment"), None)
    assert given.endswith("login: admin / the password of INUS_BACKEND_ADMIN_PASSWORD")
    assert "from-the-environment" not in given
