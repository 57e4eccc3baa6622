"""An environment without the platform's variables, so each test sets exactly what it checks."""

from __future__ import annotations

import os

import pytest

from tests.unit.security.platform_env import PLATFORM_PREFIXES


@pytest.fixture
def clean_env(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    """``monkeypatch`` after removing every ``INUS_*``, ``MQTT_URL*`` and ``MONGO_URI*`` variable."""
    for key in list(os.environ):
        if key.startswith(PLATFORM_PREFIXES):
            monkeypatch.delenv(key)
    return monkeypatch
