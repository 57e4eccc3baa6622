"""Presence: the retained online message sent on every connect, and the offline last will."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from shared.contracts import topics
from shared.contracts.assets import Availability, ServiceAvailability
from shared.contracts.base import Message


@dataclass(frozen=True, slots=True)
class Presence:
    """Builds the online and offline messages of one connection's owner."""

    topic: str
    make_online: Callable[[], Message]
    make_offline: Callable[[], Message]

    def online(self) -> tuple[str, Message]:
        """The retained message published on each (re)connect."""
        return self.topic, self.make_online()

    def offline(self) -> tuple[str, Message]:
        """The last will, also published on a clean stop."""
        return self.topic, self.make_offline()

    @classmethod
    def for_service(cls, service: str, instance: str) -> Presence:
        """Presence of a service instance on its availability topic."""

        def make(state: Availability, reason: str | None) -> Callable[[], Message]:
            return lambda: ServiceAvailability(service=service, instance=instance, state=state, reason=reason)

        return cls(
            topics.service_availability(service, instance),
            make(Availability.ONLINE, None),
            make(Availability.OFFLINE, "connection lost or service stopped"),
        )
