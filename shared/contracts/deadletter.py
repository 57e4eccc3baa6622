"""Dead letters: what a service refused, why, and the start of the original bytes."""

from __future__ import annotations

import base64

from pydantic import Field

from shared.contracts.base import Message

MAX_KEPT_BYTES = 4096


class DeadLetter(Message):
    """A message a service could not accept."""

    service: str = Field(min_length=1, max_length=64, title="Service that refused it")
    topic: str = Field(max_length=1024, title="Topic it arrived on")
    reason: str = Field(max_length=4000, title="Why it was refused")
    payload_size: int = Field(ge=0, title="Size of the original payload (bytes)")
    payload_head_b64: str = Field(max_length=8192, title="First bytes of the payload, base64")

    @classmethod
    def of(cls, service: str, topic: str, payload: bytes, reason: str) -> DeadLetter:
        """What ``service`` refused on ``topic``: the reason and the first payload bytes, cut to the limits."""
        return cls(
            service=service,
            topic=topic[:1024],
            reason=reason[:4000],
            payload_size=len(payload),
            payload_head_b64=base64.b64encode(payload[:MAX_KEPT_BYTES]).decode(),
        )
