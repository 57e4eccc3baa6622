"""Whether a secret is fit for production: not empty, long enough, not a well-known default."""

from __future__ import annotations

from urllib.parse import parse_qs, unquote, urlsplit

MIN_SECRET_LENGTH = 12
WELL_KNOWN = frozenset(
    {
        "admin",
        "changeit",
        "changeme",
        "change-me",
        "default",
        "guest",
        "inus",
        "letmein",
        "mongo",
        "mosquitto",
        "mqtt",
        "password",
        "root",
        "secret",
        "test",
    }
)
"""Words that, alone or followed by digits (``password123``), make a default anyone would try."""
_PASSWORDLESS_MECHANISMS = frozenset({"MONGODB-X509", "MONGODB-AWS", "MONGODB-OIDC", "GSSAPI"})


def weakness(secret: str, *, username: str | None = None, min_length: int = MIN_SECRET_LENGTH) -> str | None:
    """Why ``secret`` is unfit for production, or None when it is acceptable."""
    if not secret:
        return "it is empty"
    if len(secret) < min_length:
        return f"it is shorter than {min_length} characters"
    lowered = secret.lower()
    if any(lowered == word or (lowered.startswith(word) and lowered[len(word) :].isdigit()) for word in WELL_KNOWN):
        return "it is a well-known default"
    if username and username.lower() in lowered:
        return "it contains the user name"
    return None


def uri_credentials_problem(uri: str) -> str | None:
    """Why a database URI's credentials are unfit for production (none, or a weak password), or None."""
    parts = urlsplit(uri)
    mechanism = parse_qs(parts.query).get("authMechanism", [""])[0].upper()
    if mechanism in _PASSWORDLESS_MECHANISMS:
        return None
    userinfo, at, _ = parts.netloc.rpartition("@")
    if not at or not userinfo:
        return "it carries no user name and password (mongodb://USER:PASSWORD@HOST/...)"
    user, _, password = userinfo.partition(":")
    reason = weakness(unquote(password), username=unquote(user))
    return None if reason is None else f"its password is refused because {reason}"
