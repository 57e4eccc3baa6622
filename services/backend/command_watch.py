"""Every command on the bus checked against the audit trail: one the back end did not send is logged and counted.

The back end stores each command before it publishes it, so a command on the bus with no record was sent by
someone else: on the development broker (anonymous, no ACL) any client, in production an account whose ACL
is wider than it should be. It is counted on ``/metrics`` (``inus_backend_bus_commands_total{audited="no"}``)
and logged as a warning with the issuer it claims, the services that carry commands out log theirs with
the same issuer, and the two logs together show who ran what.
"""

from __future__ import annotations

import logging

from pymongo.errors import PyMongoError

from services.backend.metrics import Metrics
from services.backend.store import commands
from services.backend.store.database import Db
from shared.bus import Delivery
from shared.contracts.commands import PointCommand, TrackStartCommand, TrackStopCommand, ZoomCommand

logger = logging.getLogger(__name__)

YES, NO, UNKNOWN = "yes", "no", "unknown"
COMMANDS = (ZoomCommand, PointCommand, TrackStartCommand, TrackStopCommand)


class CommandWatch:
    """Bus handler for ``Filters.COMMANDS``."""

    def __init__(self, db: Db, metrics: Metrics) -> None:
        self.db = db
        self.metrics = metrics

    def handle(self, delivery: Delivery) -> None:
        """Count one command by kind and whether the audit trail holds it; warn when it does not."""
        message = delivery.message
        if not isinstance(message, COMMANDS):
            return
        try:
            audited = YES if commands.get(self.db, command_id=message.id) is not None else NO
        except PyMongoError as exc:
            logger.warning("could not check command %s against the audit trail: %s", message.id, exc)
            audited = UNKNOWN
        self.metrics.bus_commands.labels(kind=message.kind, audited=audited).inc()
        if audited == NO:
            logger.warning(
                "command %s (%s for %s/%s, issued_by %r) did not come through the back end: not in the audit trail",
                message.id,
                message.kind,
                message.asset,
                message.camera,
                message.issued_by,
            )
