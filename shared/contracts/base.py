"""The envelope every message shares: an id, a schema version and a timestamp."""

from __future__ import annotations

import uuid
from datetime import UTC, datetime
from typing import Annotated, ClassVar, Self

from pydantic import AwareDatetime, BaseModel, ConfigDict, Field, StringConstraints, model_validator


def utc_now() -> datetime:
    """The current time, timezone-aware, in UTC."""
    return datetime.now(UTC)


def new_id() -> str:
    """A fresh random message id (32 hex characters)."""
    return uuid.uuid4().hex


Name = Annotated[str, StringConstraints(min_length=1, max_length=64)]
"""A name inside a payload: an asset, camera, zone... (one topic level's length)."""


class Model(BaseModel):
    """Base of every contract model: frozen, strict about unknown fields, finite numbers only."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True, allow_inf_nan=False)


class Message(Model):
    """Base of every top-level payload carried on the bus.

    ``id`` makes storage idempotent: storing the same message twice changes nothing.
    """

    SCHEMA_VERSION: ClassVar[int] = 1

    id: str = Field(default_factory=new_id, min_length=1, max_length=128, title="Message id")
    schema_version: int = Field(default=1, ge=1, title="Schema version of this payload")
    timestamp: AwareDatetime = Field(default_factory=utc_now, title="When the message was produced (UTC)")

    @model_validator(mode="after")
    def _known_version(self) -> Self:
        if self.schema_version > self.SCHEMA_VERSION:
            raise ValueError(
                f"schema_version {self.schema_version} is newer than {self.SCHEMA_VERSION}, "
                f"the newest {type(self).__name__} this build understands"
            )
        return self

    def to_json(self) -> bytes:
        """Serialize to compact JSON bytes (the serializer's own bytes: ``model_dump_json`` decodes them to a str)."""
        return self.__pydantic_serializer__.to_json(self, exclude_none=False)

    @classmethod
    def from_json(cls, data: bytes | str) -> Self:
        """Parse and validate JSON bytes; raises ``pydantic.ValidationError``."""
        return cls.model_validate_json(data)
