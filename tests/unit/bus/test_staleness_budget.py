"""The staleness budget: what is older than it is dropped and counted, what is within it passes with its lag."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import pytest
from pydantic import ValidationError

from services.events.config import EventsSettings
from services.localization.config import LocalizationSettings
from services.tracking.config import TrackingSettings
from services.usv_fusion.config import FusionSettings
from shared.staleness import Staleness

T0 = datetime(2026, 6, 1, 12, 0, tzinfo=UTC)


def test_work_older_than_the_budget_is_dropped_and_counted() -> None:
    budget = Staleness(2.0, clock=T0.timestamp)
    assert budget.admit(T0 - timedelta(seconds=1.5))
    assert not budget.admit(T0 - timedelta(seconds=2.5))
    assert not budget.admit(T0 - timedelta(minutes=5))
    counts = budget.counts()
    assert (counts.processed, counts.dropped_stale, counts.budget_s) == (1, 2, 2.0)
    assert counts.lag_s == pytest.approx(1.5), "the lag is that of the last message admitted, not of a dropped one"


def test_the_lag_starts_unknown_and_a_capture_from_the_future_counts_as_no_lag() -> None:
    budget = Staleness(5.0, clock=T0.timestamp)
    assert budget.counts().lag_s is None
    assert budget.admit(T0 + timedelta(seconds=3)), "a clock a little ahead of ours is not stale"
    assert budget.counts().lag_s == 0.0


def test_the_budget_edge_is_kept() -> None:
    budget = Staleness(2.0, clock=T0.timestamp)
    assert budget.admit(T0 - timedelta(seconds=2.0)) and budget.counts().dropped_stale == 0


@pytest.mark.parametrize("bad", [0.0, -1.0, 3601.0])
def test_a_budget_out_of_range_is_refused(bad: float) -> None:
    with pytest.raises(ValueError):
        Staleness(bad)


@pytest.mark.parametrize("settings", [TrackingSettings, LocalizationSettings, FusionSettings, EventsSettings])
def test_every_stage_has_a_validated_budget_setting(settings: type) -> None:
    default = settings().staleness_budget_s
    assert 0 < default <= 10
    assert settings(staleness_budget_s=1.5).staleness_budget_s == 1.5
    for bad in (0, -2, 7200):
        with pytest.raises(ValidationError):
            settings(staleness_budget_s=bad)
