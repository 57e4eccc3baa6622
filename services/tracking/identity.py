"""Multi-object track ids that no other camera, restart or tracking worker gives out: scope, epoch, number.

``{asset}.{camera}.{epoch}-m{n}``, for example ``uav1.rgb.tq3k8w1f2a-m17``: the camera's scope, the epoch
of the camera's tracker (the second it started, base 36, and four random base-36 characters, so two workers
or two starts in one second differ), and the tracker's count of confirmed tracks. Asset and camera names
hold no dot (``[A-Za-z0-9_-]``), so the scope cannot be read two ways; the whole id uses only characters
that ids may hold on every interface (``[A-Za-z0-9_.-]``: REST paths and filters, CoT uids, topic
payloads). Where the names are too long for the 64-character id, the scope is a hash of them.
"""

from __future__ import annotations

import hashlib
import secrets
import time

MAX_ID = 64
"""The contract's longest ``Detection.track_id``."""
_DIGITS = "0123456789abcdefghijklmnopqrstuvwxyz"
_RANDOM = 4
_LONGEST_NUMBER = 12
"""Room kept for ``-m`` and the count."""


def _base36(value: int) -> str:
    out = ""
    while True:
        value, digit = divmod(value, 36)
        out = _DIGITS[digit] + out
        if value == 0:
            return out


def new_epoch(now: float | None = None) -> str:
    """A fresh epoch: the start second in base 36 and four random base-36 characters."""
    second = int(time.time() if now is None else now)
    return _base36(second) + "".join(secrets.choice(_DIGITS) for _ in range(_RANDOM))


def scope(asset: str, camera: str, epoch: str) -> str:
    """The prefix of one camera tracker's ids (hashed names where the plain ones leave no room)."""
    plain = f"{asset}.{camera}.{epoch}"
    if len(plain) + _LONGEST_NUMBER <= MAX_ID:
        return plain
    digest = hashlib.sha1(f"{asset}/{camera}".encode(), usedforsecurity=False).hexdigest()[:16]
    return f"{digest}.{epoch}"


def track_id(prefix: str, number: int) -> str:
    """The id of the tracker's ``number``-th confirmed track."""
    return f"{prefix}-m{number}"
