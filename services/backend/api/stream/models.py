"""Query model of the live stream."""

from __future__ import annotations

from pydantic import Field, field_validator

from services.backend.api.common import StrictModel
from services.backend.live.channels import CHANNELS


class StreamQuery(StrictModel):
    """Which channels to receive and where to resume."""

    channels: list[str] | None = Field(default=None, title="Channels (default: all)")
    last_event_id: int | None = Field(
        default=None, ge=0, title="Resume after this id (the Last-Event-ID header takes precedence)"
    )
    access_token: str | None = Field(
        default=None, max_length=200, title="Bearer token, for clients (EventSource) that cannot send headers"
    )

    @field_validator("channels")
    @classmethod
    def _known(cls, value: list[str] | None) -> list[str] | None:
        if value is not None:
            unknown = sorted(set(value) - set(CHANNELS))
            if unknown:
                raise ValueError(f"unknown channels {unknown}; known: {sorted(CHANNELS)}")
        return value
