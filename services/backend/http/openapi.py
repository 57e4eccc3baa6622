"""The OpenAPI 3.1 document, generated from the route table and the pydantic models."""

from __future__ import annotations

import re
from typing import Any

from pydantic import BaseModel
from pydantic.json_schema import models_json_schema

from services.backend.http.errors import ErrorBody
from services.backend.http.routing import RouteSpec

REF = "#/components/schemas/{model}"
_PATH_ARG = re.compile(r"<(?:[a-z]+:)?([A-Za-z_][A-Za-z0-9_]*)>")
_JSON = "application/json"


def openapi_path(rule: str) -> str:
    """A Flask rule (``/tracks/<track_id>``) as an OpenAPI path (``/tracks/{track_id}``)."""
    return _PATH_ARG.sub(r"{\1}", rule)


def _schemas(specs: list[RouteSpec]) -> tuple[dict[tuple[type[BaseModel], str], Any], dict[str, Any]]:
    wanted: dict[tuple[type[BaseModel], str], None] = {(ErrorBody, "serialization"): None}
    for spec in specs:
        for model, mode in ((spec.query, "validation"), (spec.body, "validation"), (spec.response, "serialization")):
            if model is not None:
                wanted[(model, mode)] = None
    refs, defs = models_json_schema(list(wanted), ref_template=REF)  # type: ignore[arg-type]
    return dict(refs), defs.get("$defs", {})  # type: ignore[arg-type]


def _parameters(spec: RouteSpec) -> list[dict[str, Any]]:
    params: list[dict[str, Any]] = [
        {"name": name, "in": "path", "required": True, "schema": {"type": "string"}}
        for name in _PATH_ARG.findall(spec.rule)
    ]
    if spec.query is not None:
        schema = spec.query.model_json_schema(ref_template=REF)
        required = set(schema.get("required", []))
        for name, prop in schema.get("properties", {}).items():
            param: dict[str, Any] = {"name": name, "in": "query", "required": name in required, "schema": prop}
            if "title" in prop:
                param["description"] = prop["title"]
            params.append(param)
    if spec.rule.endswith("/stream"):
        params.append(
            {
                "name": "Last-Event-ID",
                "in": "header",
                "required": False,
                "schema": {"type": "string"},
                "description": "Resume after this event id (sent by EventSource on reconnect)",
            }
        )
    return params


def _content(spec: RouteSpec, refs: dict[tuple[type[BaseModel], str], Any]) -> dict[str, Any]:
    content: dict[str, Any] = {}
    for media in spec.media:
        if media == _JSON and spec.response is not None:
            content[media] = {"schema": refs[(spec.response, "serialization")]}
        elif media == "application/geo+json":
            content[media] = {"schema": {"$ref": REF.format(model="GeoJSON")}}
        elif media != _JSON:
            content[media] = {"schema": {"type": "string"}}
    return content


def _operation(spec: RouteSpec, refs: dict[tuple[type[BaseModel], str], Any]) -> dict[str, Any]:
    error = {"description": "Error", "content": {_JSON: {"schema": refs[(ErrorBody, "serialization")]}}}
    responses: dict[str, Any] = {}
    if spec.status == 204:
        responses["204"] = {"description": "Done, no content"}
    else:
        responses[str(spec.status)] = {"description": spec.summary, "content": _content(spec, refs)}
    for code in spec.also:
        responses[str(code)] = {"description": spec.summary, "content": _content(spec, refs)}
    codes: set[int] = set(spec.errors)
    if spec.query is not None or spec.body is not None or spec.upload:
        codes.add(400)
    if spec.upload:
        codes |= {413, 415}
    if spec.role is not None:
        codes |= {401, 403}
    if "<" in spec.rule:
        codes.add(404)
    if spec.rule.endswith("/auth/login"):
        codes |= {401, 429}
    for code in sorted(codes):
        responses[str(code)] = error
    if 429 in codes:
        wait = {"description": "Seconds until another login is accepted", "schema": {"type": "integer", "minimum": 1}}
        responses["429"] = {**error, "description": "Too many failed logins", "headers": {"Retry-After": wait}}
    op: dict[str, Any] = {
        "operationId": spec.endpoint.replace(".", "_"),
        "summary": spec.summary,
        "tags": [spec.tag],
        "parameters": _parameters(spec),
        "responses": responses,
        "security": [{"bearer": []}] if spec.role is not None else [],
    }
    if spec.role is not None:
        op["x-required-role"] = spec.role.value
    if spec.body is not None:
        op["requestBody"] = {"required": True, "content": {_JSON: {"schema": refs[(spec.body, "validation")]}}}
    if spec.upload:
        file = {"type": "string", "contentEncoding": "binary"}
        op["requestBody"] = {"required": True, "content": {m: {"schema": file} for m in spec.upload}}
    return op


def document(specs: list[RouteSpec], *, title: str, version: str) -> dict[str, Any]:
    """The whole document."""
    refs, defs = _schemas(specs)
    defs["GeoJSON"] = {
        "type": "object",
        "title": "GeoJSON (RFC 7946) Feature or FeatureCollection; a collection carries next_cursor",
        "required": ["type"],
        "properties": {"type": {"enum": ["Feature", "FeatureCollection"]}},
    }
    paths: dict[str, dict[str, Any]] = {}
    for spec in specs:
        paths.setdefault(openapi_path(spec.rule), {})[spec.method.lower()] = _operation(spec, refs)
    return {
        "openapi": "3.1.0",
        "info": {"title": title, "version": version},
        "paths": paths,
        "components": {
            "schemas": defs,
            "securitySchemes": {"bearer": {"type": "http", "scheme": "bearer", "description": "Session or API token"}},
        },
    }
