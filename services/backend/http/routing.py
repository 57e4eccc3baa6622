"""Routes declared once with their role, typed query/body models and response model.

The same table drives request parsing, authorization and the OpenAPI document, so they cannot drift.
"""

from __future__ import annotations

import functools
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from flask import Blueprint, Response, request
from pydantic import BaseModel, ValidationError

from services.backend.http.auth import authorize
from services.backend.http.errors import ApiError, invalid
from services.backend.security.depth import TooDeep, load_json
from services.backend.security.principals import Role

MAX_LIST_VALUES = 100
UPLOAD_MAX_BYTES = 16 * 1024 * 1024
"""A route that takes a file as its body (``upload``) accepts this many bytes (JSON bodies stay at the app's limit)."""


@dataclass(frozen=True, slots=True)
class RouteSpec:
    """One route of the API, as the OpenAPI document describes it."""

    method: str
    rule: str
    endpoint: str
    summary: str
    tag: str
    role: Role | None
    query: type[BaseModel] | None = None
    body: type[BaseModel] | None = None
    response: type[BaseModel] | None = None
    status: int = 200
    media: tuple[str, ...] = ("application/json",)
    token_in_query: bool = False
    upload: tuple[str, ...] = ()
    """Media types of a file sent as the raw body (the view gets it as ``upload``: bytes and media type)."""
    errors: tuple[int, ...] = ()
    """Error statuses of the route's own (409, 503...), documented beside those every route of its kind has."""
    also: tuple[int, ...] = ()
    """Further statuses answered with the response model (``/health``'s 503 while degraded)."""


class Api:
    """A blueprint plus the specs of its routes."""

    def __init__(self, name: str, tag: str, url_prefix: str = "") -> None:
        self.blueprint = Blueprint(name, __name__, url_prefix=url_prefix or None)
        self.tag = tag
        self.prefix = url_prefix
        self.specs: list[RouteSpec] = []

    def route(
        self,
        method: str,
        rule: str,
        *,
        summary: str,
        role: Role | None,
        query: type[BaseModel] | None = None,
        body: type[BaseModel] | None = None,
        response: type[BaseModel] | None = None,
        status: int = 200,
        media: tuple[str, ...] = ("application/json",),
        token_in_query: bool = False,
        upload: tuple[str, ...] = (),
        errors: tuple[int, ...] = (),
        also: tuple[int, ...] = (),
    ) -> Callable[[Callable[..., Any]], Callable[..., Response]]:
        """Register a view: it receives path arguments, and ``query``/``body`` as validated models."""

        def decorate(fn: Callable[..., Any]) -> Callable[..., Response]:
            spec = RouteSpec(
                method,
                self.prefix + rule,
                f"{self.blueprint.name}.{fn.__name__}",
                summary,
                self.tag,
                role,
                query,
                body,
                response,
                status,
                media,
                token_in_query,
                upload,
                errors,
                also,
            )
            self.specs.append(spec)

            @functools.wraps(fn)
            def view(**path: Any) -> Response:
                authorize(role, token_in_query)
                kwargs: dict[str, Any] = dict(path)
                if query is not None:
                    kwargs["query"] = parse_query(query)
                if body is not None:
                    kwargs["body"] = parse_body(body)
                if upload:
                    kwargs["upload"] = parse_upload(upload)
                return render(fn(**kwargs), status)

            self.blueprint.add_url_rule(rule, endpoint=fn.__name__, view_func=view, methods=[method])
            return view

        return decorate


def _is_list(annotation: Any) -> bool:
    origin = typing.get_origin(annotation)
    if origin is list:
        return True
    return any(typing.get_origin(a) is list for a in typing.get_args(annotation))


def parse_query(model: type[BaseModel]) -> BaseModel:
    """Query parameters as ``model``: lists from repeated or comma-separated values; unknown names refused."""
    data: dict[str, Any] = {}
    for name in request.args:
        values = request.args.getlist(name)
        field_info = model.model_fields.get(name)
        if field_info is not None and _is_list(field_info.annotation):
            items = [part.strip() for value in values for part in value.split(",") if part.strip()]
            if len(items) > MAX_LIST_VALUES:
                raise ApiError(400, "invalid_request", f"at most {MAX_LIST_VALUES} values for {name}")
            data[name] = items
        elif len(values) > 1:
            raise ApiError(400, "invalid_request", f"query parameter {name} given more than once")
        else:
            data[name] = values[0]
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise invalid(exc, "query parameters") from exc


def parse_body(model: type[BaseModel]) -> BaseModel:
    """The JSON body as ``model`` (an object at most MAX_DEPTH deep, validated; unknown fields refused)."""
    if not request.is_json:
        raise ApiError(415, "unsupported_media_type", "send the body as application/json")
    try:
        data = load_json(request.get_data(cache=False))
    except TooDeep as exc:
        raise ApiError(400, "invalid_json", f"the body is refused: {exc}") from exc
    except ValueError as exc:
        raise ApiError(400, "invalid_json", "the body is not valid JSON") from exc
    if not isinstance(data, dict):
        raise ApiError(400, "invalid_json", "the body must be a JSON object")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise invalid(exc, "body") from exc


@dataclass(frozen=True, slots=True)
class Upload:
    """A file sent as a request's raw body."""

    data: bytes
    media_type: str


def parse_upload(media: tuple[str, ...]) -> Upload:
    """The raw body, when its Content-Type is one of ``media`` and it fits UPLOAD_MAX_BYTES."""
    if request.mimetype not in media:
        raise ApiError(415, "unsupported_media_type", f"send the file as one of: {', '.join(media)}")
    request.max_content_length = UPLOAD_MAX_BYTES
    return Upload(request.get_data(cache=False), request.mimetype)


def json_response(model: BaseModel, status: int = 200, mimetype: str = "application/json") -> Response:
    """A pydantic model as a JSON response."""
    return Response(model.model_dump_json(), status=status, mimetype=mimetype)


def render(result: Any, status: int) -> Response:
    """A view's return value as a response: models become JSON, responses pass through."""
    if isinstance(result, Response):
        return result
    if isinstance(result, BaseModel):
        return json_response(result, status)
    if result is None:
        return Response(status=204)
    raise TypeError(f"a view returned {type(result).__name__}")
