"""JSON errors with a stable code: ``{"error": {"code": "...", "message": "..."}}`` for every failure."""

from __future__ import annotations

import logging
from typing import Any

from flask import Flask, Response
from pydantic import BaseModel, Field, ValidationError
from werkzeug.exceptions import HTTPException

logger = logging.getLogger(__name__)

_HTTP_CODES = {
    400: "bad_request",
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    406: "not_acceptable",
    409: "conflict",
    413: "payload_too_large",
    415: "unsupported_media_type",
    429: "rate_limited",
    500: "internal_error",
    503: "unavailable",
}


class ErrorDetail(BaseModel):
    """What went wrong."""

    code: str = Field(title="Stable machine-readable code")
    message: str = Field(title="Human-readable explanation")
    details: list[dict[str, Any]] | None = Field(default=None, title="Per-field problems, for invalid requests")


class ErrorBody(BaseModel):
    """The body of every error response."""

    error: ErrorDetail = Field(title="The error")


class ApiError(Exception):
    """An error the API reports as JSON with ``status`` and a stable ``code``."""

    def __init__(
        self,
        status: int,
        code: str,
        message: str,
        *,
        details: list[dict[str, Any]] | None = None,
        headers: dict[str, str] | None = None,
    ) -> None:
        super().__init__(message)
        self.status = status
        self.code = code
        self.message = message
        self.details = details
        self.headers = headers or {}


def invalid(exc: ValidationError, what: str) -> ApiError:
    """A 400 ``invalid_request`` listing each invalid field (never echoing the rejected values)."""
    details = [
        {"field": ".".join(str(p) for p in e["loc"]) or what, "problem": e["msg"]}
        for e in exc.errors(include_url=False)
    ]
    return ApiError(400, "invalid_request", f"invalid {what}", details=details[:20])


def error_response(status: int, code: str, message: str, details: list[dict[str, Any]] | None = None) -> Response:
    """The JSON response of an error."""
    body = ErrorBody(error=ErrorDetail(code=code, message=message, details=details))
    return Response(body.model_dump_json(exclude_none=True), status=status, mimetype="application/json")


def register(app: Flask) -> None:
    """Turn API errors, HTTP errors and unexpected exceptions into JSON error responses."""

    @app.errorhandler(ApiError)
    def _api(exc: ApiError) -> Response:
        response = error_response(exc.status, exc.code, exc.message, exc.details)
        response.headers.update(exc.headers)
        return response

    @app.errorhandler(HTTPException)
    def _http(exc: HTTPException) -> Response:
        status = exc.code or 500
        response = error_response(status, _HTTP_CODES.get(status, "http_error"), exc.description or exc.name)
        if status == 405 and exc.response is None:
            allowed = exc.get_headers()
            response.headers.update({k: v for k, v in allowed if k.lower() == "allow"})
        return response

    @app.errorhandler(Exception)
    def _unexpected(exc: Exception) -> Response:
        logger.exception("unhandled error")
        return error_response(500, "internal_error", "internal error")
