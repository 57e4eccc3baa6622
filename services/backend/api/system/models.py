"""Response models of the system routes."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from services.backend.api.common import StrictModel


class Check(StrictModel):
    """One dependency's state."""

    ok: bool = Field(title="Reachable")
    detail: str | None = Field(default=None, title="Why not, when not")


class Health(StrictModel):
    """Whether the back end can do its work: 200 when everything is reachable, else 503."""

    status: Literal["ok", "degraded"] = Field(title="ok or degraded")
    database: Check = Field(title="MongoDB")
    broker: Check = Field(title="MQTT broker")
    ingest_pending: int = Field(title="Messages received but not yet stored")
