"""Request and response models of the alerts domain."""

from __future__ import annotations

from pydantic import Field

from services.backend.api.common import ListQuery, StrictModel
from shared.contracts.events import Alert, AlertKind, Severity


class AlertQuery(ListQuery):
    """Filters of the alert list."""

    kind: list[AlertKind] | None = Field(default=None, title="What raised them")
    severity: list[Severity] | None = Field(default=None, title="Severities")
    open: bool | None = Field(default=None, title="true: not yet acknowledged; false: acknowledged")


class AlertPage(StrictModel):
    """A page of alerts, newest first unless sorted otherwise."""

    items: list[Alert] = Field(title="Alerts")
    next_cursor: str | None = Field(title="Cursor of the next page; null on the last page")
