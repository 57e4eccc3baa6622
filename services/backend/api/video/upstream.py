"""HTTP with ingest (a WHEP exchange, a recorded segment fetched): no redirects, no environment proxies, a timeout."""

from __future__ import annotations

import http.client
import urllib.error
import urllib.request
from collections.abc import Iterable
from dataclasses import dataclass, field
from email.message import Message

from shared.settings.endpoints import http_origin

MAX_REPLY_BYTES = 256 * 1024
"""Largest reply read from an upstream (an SDP answer is a few kilobytes)."""


class Unreachable(Exception):
    """The upstream did not answer: refused, unresolvable, reset, or too slow (``timed_out``)."""

    def __init__(self, reason: str, *, timed_out: bool = False) -> None:
        super().__init__(reason)
        self.timed_out = timed_out


@dataclass(frozen=True, slots=True)
class Reply:
    """What the upstream answered."""

    status: int
    body: bytes
    content_type: str | None
    headers: dict[str, str] = field(default_factory=dict)


class NotAllowed(Exception):
    """The upstream is not one of the ingest servers the back end may call (its token would go elsewhere)."""


def check_allowed(url: str, origins: Iterable[str]) -> None:
    """Raise :class:`NotAllowed` unless ``url`` lies on one of ``origins`` (compared as ``scheme://host:port``)."""
    try:
        where = http_origin(url)
    except ValueError as exc:
        raise NotAllowed(str(exc)) from exc
    if where not in {http_origin(o) for o in origins}:
        raise NotAllowed(f"{where} is not an ingest origin the back end may call")


class _NoRedirect(urllib.request.HTTPRedirectHandler):
    """A redirect is an answer like any other: it is never followed to another address."""

    def redirect_request(self, *_args: object, **_kwargs: object) -> None:
        return None


_OPENER = urllib.request.build_opener(urllib.request.ProxyHandler({}), _NoRedirect())
_KEPT = ("Location", "ETag", "Retry-After", "Allow")


def _reply(status: int, body: bytes, headers: Message) -> Reply:
    kept = {name: value for name in _KEPT if (value := headers.get(name)) is not None}
    return Reply(status, body, headers.get_content_type() if headers.get("Content-Type") else None, kept)


def _send(request: urllib.request.Request, timeout_s: float, max_bytes: int) -> Reply:
    """The reply to ``request``, whatever its status, its body up to ``max_bytes``; raises Unreachable."""
    try:
        with _OPENER.open(request, timeout=timeout_s) as response:
            body = response.read(max_bytes + 1)
            if len(body) > max_bytes:
                raise Unreachable(f"more than {max_bytes} bytes")
            return _reply(response.status, body, response.headers)
    except urllib.error.HTTPError as exc:
        with exc:
            return _reply(exc.code, exc.read(MAX_REPLY_BYTES), exc.headers)
    except TimeoutError as exc:
        raise Unreachable(f"no answer within {timeout_s:g} s", timed_out=True) from exc
    except urllib.error.URLError as exc:
        if isinstance(exc.reason, TimeoutError):
            raise Unreachable(f"no answer within {timeout_s:g} s", timed_out=True) from exc
        raise Unreachable(str(exc.reason)) from exc
    except (OSError, http.client.HTTPException) as exc:  # reset, closed mid-reply, or not HTTP at all
        raise Unreachable(str(exc) or type(exc).__name__) from exc


def fetch(url: str, *, token: str | None, timeout_s: float, max_bytes: int) -> Reply:
    """GET ``url`` whole (a recorded segment, up to ``max_bytes``), whatever the status; raises Unreachable."""
    headers = {"Authorization": f"Bearer {token}"} if token is not None else {}
    return _send(urllib.request.Request(url, headers=headers, method="GET"), timeout_s, max_bytes)


def exchange(
    method: str,
    url: str,
    *,
    body: bytes | None,
    content_type: str | None,
    token: str | None,
    timeout_s: float,
) -> Reply:
    """Send one request to ``url`` and return the reply, whatever its status; raises Unreachable."""
    headers = {"Accept": "application/sdp, text/plain"}
    if content_type is not None:
        headers["Content-Type"] = content_type
    if token is not None:
        headers["Authorization"] = f"Bearer {token}"
    request = urllib.request.Request(url, data=body, headers=headers, method=method)
    return _send(request, timeout_s, MAX_REPLY_BYTES)
