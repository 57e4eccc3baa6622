"""Dead letters other services published: kept for a while to diagnose what was refused."""

from __future__ import annotations

from datetime import datetime

from services.backend.store.documents import message_doc
from services.backend.store.writes import Writes
from shared.contracts.deadletter import DeadLetter

DEAD_LETTERS = "dead_letters"


def writes(message: DeadLetter, now: datetime) -> Writes:
    """A dead letter is kept (no live channel)."""
    return Writes(inserts=[(DEAD_LETTERS, message_doc(message, key=message.timestamp, seq=None, stored_at=now))])
