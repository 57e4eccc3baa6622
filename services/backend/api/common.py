"""Query pieces every list route shares: names, time range, bounding box, cursor, limit, sorting."""

from __future__ import annotations

from typing import Annotated, Literal, Self

from pydantic import AwareDatetime, BaseModel, ConfigDict, Field, StringConstraints, field_validator, model_validator

from services.backend.http import cursor
from services.backend.http.context import ctx
from services.backend.http.errors import ApiError
from services.backend.store.query import Box, Window

Name = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9_-]{1,64}$")]
Ident = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9_:.-]{1,160}$")]


class StrictModel(BaseModel):
    """Request and response models refuse unknown fields."""

    model_config = ConfigDict(extra="forbid")


class ListQuery(StrictModel):
    """Time range, paging and sorting of a list route."""

    start: AwareDatetime | None = Field(default=None, title="From this time (inclusive, ISO 8601 with zone)")
    end: AwareDatetime | None = Field(default=None, title="Until this time (exclusive, ISO 8601 with zone)")
    cursor: str | None = Field(default=None, max_length=1024, title="Opaque cursor from the previous page")
    limit: int = Field(default=100, ge=1, le=10_000, title="Page size")
    sort: Literal["time", "-time"] = Field(default="-time", title="time: oldest first; -time: newest first")

    @model_validator(mode="after")
    def _range(self) -> Self:
        if self.start is not None and self.end is not None and self.end <= self.start:
            raise ValueError("end must be after start")
        return self

    def window(self) -> Window:
        """The store window of this query (its cursor checked against its filters)."""
        page_max = ctx().settings.page_max
        if self.limit > page_max:
            raise ApiError(400, "invalid_request", f"limit must be at most {page_max}")
        return Window(self.start, self.end, cursor.decode(self.cursor, self), self.sort == "-time")

    def next_cursor(self, key: str | None) -> str | None:
        """The cursor of the next page, if there is one."""
        return None if key is None else cursor.encode(key, self)


class BoxQuery(StrictModel):
    """A ``bbox=min_lon,min_lat,max_lon,max_lat`` filter."""

    bbox: str | None = Field(default=None, max_length=200, title="min_lon,min_lat,max_lon,max_lat (WGS84 degrees)")

    @field_validator("bbox")
    @classmethod
    def _bbox(cls, value: str | None) -> str | None:
        if value is not None:
            parse_box(value)
        return value

    def box(self) -> Box | None:
        """The parsed box."""
        return None if self.bbox is None else parse_box(self.bbox)


def parse_box(text: str) -> Box:
    """Four comma-separated numbers within WGS84 bounds, min before max."""
    try:
        min_lon, min_lat, max_lon, max_lat = (float(part) for part in text.split(","))
    except ValueError as exc:
        raise ValueError("bbox must be four numbers: min_lon,min_lat,max_lon,max_lat") from exc
    if not (-180 <= min_lon <= max_lon <= 180 and -90 <= min_lat <= max_lat <= 90):
        raise ValueError("bbox must satisfy -180 <= min_lon <= max_lon <= 180 and -90 <= min_lat <= max_lat <= 90")
    return Box(min_lon, min_lat, max_lon, max_lat)


def not_found(what: str, ident: str) -> ApiError:
    """404 with a stable code."""
    return ApiError(404, "not_found", f"no {what} {ident!r}"[:200])
