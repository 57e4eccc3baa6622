"""Which detections the localization workers subscribe to."""

from __future__ import annotations

from typing import Any

import pytest

from services.localization.config import LocalizationSettings
from services.localization.service import LocalizationService, subscribe
from shared.contracts.topics import Filters


class RecordingBus:
    """Records the filters and share groups subscribed to."""

    def __init__(self) -> None:
        self.subscribed: list[tuple[str, str | None]] = []

    def subscribe(self, topic_filter: str, _handler: Any, *, share_group: str | None = None) -> None:
        self.subscribed.append((topic_filter, share_group))


@pytest.mark.parametrize(("source", "expected"), [("detections", Filters.DETECTIONS), ("tracked", Filters.TRACKED)])
def test_workers_take_raw_or_tracked_detections_and_track_updates(source: str, expected: str) -> None:
    settings = LocalizationSettings(detections_from=source, share_group="loc")
    bus = RecordingBus()
    subscribe(LocalizationService(settings, lambda *_: None), bus)  # type: ignore[arg-type]
    assert bus.subscribed == [(expected, "loc"), (Filters.TRACKS, "loc")]
