"""The deliveries of one test subscription, with a bounded wait (the bus handler the integration tests give)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from shared.bus import Delivery


class Inbox:
    """A bus handler that keeps every delivery; :meth:`wait_for` waits until they satisfy a predicate."""

    def __init__(self, timeout_s: float = 10.0) -> None:
        self.items: list[Delivery] = []
        self.timeout_s = timeout_s
        self._cond = threading.Condition()

    def __call__(self, delivery: Delivery) -> None:
        with self._cond:
            self.items.append(delivery)
            self._cond.notify_all()

    def wait_for(self, predicate: Callable[[list[Delivery]], bool], timeout: float | None = None) -> bool:
        """Whether ``predicate(items)`` held within ``timeout`` (the inbox's own when None)."""
        with self._cond:
            return self._cond.wait_for(lambda: predicate(self.items), self.timeout_s if timeout is None else timeout)

    def with_id(self, message_id: str) -> list[Any]:
        """The messages delivered with this message id."""
        with self._cond:
            return [d.message for d in self.items if d.message.id == message_id]
